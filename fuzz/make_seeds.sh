#!/usr/bin/env bash
# Regenerates the committed seed corpora fuzz/corpus/<target>/ from the
# repository's own data (run from anywhere; needs target/release/pulsar-nav,
# python3 and the zstd CLI). Each seed is small (< 8 kB).
#   par         data/pint/gbt_6h_10s/par/*.par (three of them)
#   tim         the first 12 lines of three data/pint/gbt_6h_10s/flat_1us/*.tim.gz
#   params_yaml launch_params/*.yaml
#   bag_reader  a 6 s leo simulation (zstd), the same bag uncompressed, and
#               its first half (an unfinished bag)
#   cdr         type byte + CDR payload of the first message of each type in
#               that bag and in its `solve` output
#   pipeline    three fixed pseudo-random byte strings (seeded)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=target/release/pulsar-nav
C=fuzz/corpus
rm -rf "$C"; mkdir -p "$C"/{par,tim,params_yaml,bag_reader,cdr,pipeline}
for p in J1730-2304 B1937+21 J0437-4715; do
  cp "data/pint/gbt_6h_10s/par/$p.par" "$C/par/$p.par"
  gzip -dc "data/pint/gbt_6h_10s/flat_1us/$p.tim.gz" | sed -n 1,12p > "$C/tim/$p.tim"
done
cp launch_params/*.yaml "$C/params_yaml/"
T=$(mktemp -d)
"$BIN" simulate --scenario leo --duration-s 6 --sample-s 1 --noise-s 1e-7 --seed 1 -o "$T/leo.mcap" >/dev/null
"$BIN" solve "$T/leo.mcap" -o "$T/fix.mcap" --method octet --fix-interval-s 1 >/dev/null
cp "$T/leo.mcap" "$C/bag_reader/leo_zstd.mcap"
python3 - "$T" "$C" <<'PY'
import struct, subprocess, sys
T, C = sys.argv[1], sys.argv[2]
# Type index of fuzz_targets/cdr.rs for the types the bags hold.
INDEX = {"pulsar_nav_msgs/msg/PulseArrival": 16, "pulsar_nav_msgs/msg/SourceSet": 20,
         "pulsar_nav_msgs/msg/Truth": 21, "pulsar_nav_msgs/msg/NavFix": 18,
         "geometry_msgs/msg/PoseWithCovarianceStamped": 6}
def records(b, p, end):
    while p + 9 <= end:
        op = b[p]; n = struct.unpack_from("<Q", b, p + 1)[0]
        yield op, b[p + 9:p + 9 + n], p
        p += 9 + n
def string(b, p):
    n = struct.unpack_from("<I", b, p)[0]; return b[p + 4:p + 4 + n].decode(), p + 4 + n
def chunk_body(body):
    p = 24; crc = body[p:p + 4]; comp, p = string(body, p + 4)
    n = struct.unpack_from("<Q", body, p)[0]; data = body[p + 8:p + 8 + n]
    if comp == "zstd":
        data = subprocess.run(["zstd", "-dc"], input=data, capture_output=True, check=True).stdout
    return data
def uncompressed(b):
    out = bytearray(b[:8])
    for op, body, p in records(b, 8, len(b)):
        if op == 0x06:
            data = chunk_body(body)
            hdr = body[:16] + struct.pack("<QI", len(data), 0) + struct.pack("<I", 0) + struct.pack("<Q", len(data))
            rec = hdr + data
            out += bytes([op]) + struct.pack("<Q", len(rec)) + rec
        elif op in (0x02,):
            out += bytes([0x0F]) + struct.pack("<Q", 4) + b"\0\0\0\0"  # data end, no summary
            out += bytes([op]) + struct.pack("<Q", 20) + b"\0" * 20 + b[:8]
            break
        else:
            out += b[p:p + 9 + len(body)]
        if op == 0x0F:
            continue
    return bytes(out)
seen = set()
for name in ("leo.mcap", "fix.mcap"):
    b = open(f"{T}/{name}", "rb").read()
    schemas, chans = {}, {}
    for op, body, _ in records(b, 8, len(b)):
        if op != 0x06:
            continue
        d = chunk_body(body)
        for iop, ib, _ in records(d, 0, len(d)):
            if iop == 0x03:
                sid = struct.unpack_from("<H", ib)[0]; schemas[sid], _ = string(ib, 2)
            elif iop == 0x04:
                cid, sid = struct.unpack_from("<HH", ib); chans[cid] = schemas.get(sid, "")
            elif iop == 0x05:
                ty = chans.get(struct.unpack_from("<H", ib)[0], "")
                if ty in INDEX and ty not in seen:
                    seen.add(ty)
                    open(f"{C}/cdr/{ty.split('/')[-1]}.bin", "wb").write(bytes([INDEX[ty]]) + ib[22:])
    if name == "leo.mcap":
        u = uncompressed(b)
        open(f"{C}/bag_reader/leo_uncompressed.mcap", "wb").write(u)
        open(f"{C}/bag_reader/leo_unfinished.mcap", "wb").write(b[: len(b) // 2])
import random
r = random.Random(9)
for k in range(3):
    open(f"{C}/pipeline/random{k}.bin", "wb").write(bytes(r.randrange(256) for _ in range(64 + 200 * k)))
PY
rm -rf "$T"
du -ab "$C" | sort -n | tail -n 25
