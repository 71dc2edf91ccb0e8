#!/usr/bin/env python3
"""Independent checks of pulsar-nav's MCAP bags and type hashes.

Run by scripts/peers/bags.sh inside .venv-bags (rosbags 0.11.9, mcap 1.6.0,
mcap-ros2-support 0.6.0). Prints one PASS/FAIL line per check and exits 1 if
any failed.

  check_bags.py --bag SAMPLE.mcap --expected SAMPLE.expected.json
                --read-bag READ_BAG_BINARY --msg-dir msg/msg --workdir DIR
                [--install ROS_MSGS_INSTALL] [--ros-venv .venv-ros]
                [--our-bag BAG ...] [--legacy-bag V1.mcap]
                [--pulsar-nav BIN --solve-source ARRIVALS.mcap]
"""

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

FAILED = []
PASSED = []


def report(ok, name, detail=''):
    print(f"{'PASS' if ok else 'FAIL'}: {name}{(': ' + detail) if detail else ''}", flush=True)
    (PASSED if ok else FAILED).append(name)


def diff(expected, got, path='msg'):
    """First difference between an expected JSON value and a decoded object, or None."""
    if isinstance(expected, dict):
        for k, v in expected.items():
            if not hasattr(got, k):
                return f'{path}.{k} missing'
            d = diff(v, getattr(got, k), f'{path}.{k}')
            if d:
                return d
        return None
    if isinstance(expected, list):
        got = list(got.tolist() if isinstance(got, np.ndarray) else got)
        if len(got) != len(expected):
            return f'{path}: length {len(got)} != {len(expected)}'
        for i, (e, g) in enumerate(zip(expected, got)):
            d = diff(e, g, f'{path}[{i}]')
            if d:
                return d
        return None
    if expected is None:
        # serde_json writes NaN as null.
        ok = isinstance(got, (float, np.floating)) and math.isnan(got)
        return None if ok else f'{path}: {got!r} is not NaN (null in our JSON)'
    if isinstance(expected, bool):
        return None if bool(got) == expected and isinstance(got, (bool, np.bool_)) else f'{path}: {got!r} != {expected!r}'
    if isinstance(expected, float):
        g = float(got)
        same = g == expected and math.copysign(1, g) == math.copysign(1, expected)
        return None if same else f'{path}: {g!r} != {expected!r}'
    if isinstance(expected, int):
        return None if int(got) == expected else f'{path}: {got!r} != {expected!r}'
    return None if got == expected else f'{path}: {got!r} != {expected!r}'


def our_typestore(msg_dir):
    """Kilted typestore plus our types, registered from msg/msg/*.msg text."""
    ts = get_typestore(Stores.ROS2_KILTED)
    types = {}
    for f in sorted(Path(msg_dir).glob('*.msg')):
        types.update(get_types_from_msg(f.read_text(), f'pulsar_nav_msgs/msg/{f.stem}'))
    ts.register(types)
    return ts


def check_written_bag(args, expected, ts):
    topics = expected['topics']
    # rosbags, with only the definitions found in the bag.
    try:
        got = {t: [] for t in topics}
        with AnyReader([Path(args.bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
            for conn, log_time, raw in reader.messages():
                got.setdefault(conn.topic, []).append((log_time, reader.deserialize(raw, conn.msgtype), conn))
        problems = []
        for topic, spec in topics.items():
            msgs = got.get(topic, [])
            if len(msgs) != len(spec['messages']):
                problems.append(f'{topic}: {len(msgs)} messages, expected {len(spec["messages"])}')
                continue
            for (lt, obj, conn), e in zip(msgs, spec['messages']):
                if conn.msgtype != spec['type']:
                    problems.append(f'{topic}: type {conn.msgtype}')
                if lt != e['log_time']:
                    problems.append(f'{topic}: log time {lt} != {e["log_time"]}')
                d = diff(e['msg'], obj)
                if d:
                    problems.append(f'{topic}: {d}')
        report(not problems, 'rosbags decodes every topic of our bag with the right values', '; '.join(problems[:5]))
    except Exception as exc:  # noqa: BLE001
        report(False, 'rosbags decodes every topic of our bag with the right values', repr(exc))

    # mcap-ros2-support, from the schema text alone.
    try:
        problems = []
        counts = {t: 0 for t in topics}
        with open(args.bag, 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            header = reader.get_header()
            if header.profile != 'ros2':
                problems.append(f'profile {header.profile!r}')
            for schema, channel, message, obj in reader.iter_decoded_messages():
                spec = topics[channel.topic]
                e = spec['messages'][counts[channel.topic]]
                counts[channel.topic] += 1
                if schema.name != spec['type'] or schema.encoding != 'ros2msg' or channel.message_encoding != 'cdr':
                    problems.append(f'{channel.topic}: schema {schema.name}/{schema.encoding}/{channel.message_encoding}')
                if message.data[:4] != b'\x00\x01\x00\x00':
                    problems.append(f'{channel.topic}: encapsulation {message.data[:4].hex()}')
                if message.log_time != e['log_time']:
                    problems.append(f'{channel.topic}: log time')
                d = diff(e['msg'], obj)
                if d:
                    problems.append(f'{channel.topic}: {d}')
            for t, spec in topics.items():
                if counts[t] != len(spec['messages']):
                    problems.append(f'{t}: {counts[t]} messages')
        report(not problems, 'mcap-ros2-support decodes every topic of our bag with the right values', '; '.join(problems[:5]))
    except Exception as exc:  # noqa: BLE001
        report(False, 'mcap-ros2-support decodes every topic of our bag with the right values', repr(exc))

    # Channel metadata, the rosbag2 metadata record, statistics.
    try:
        problems = []
        with open(args.bag, 'rb') as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            for ch in summary.channels.values():
                spec = topics[ch.topic]
                h = ch.metadata.get('topic_type_hash')
                if h != spec['hash'] or h != ts.hash_rihs01(spec['type']):
                    problems.append(f'{ch.topic}: topic_type_hash {h} vs ours {spec["hash"]} vs rosbags {ts.hash_rihs01(spec["type"])}')
                qos = YAML(typ='safe').load(ch.metadata.get('offered_qos_profiles', ''))
                if not (isinstance(qos, list) and qos and qos[0].get('history') == 'keep_last'):
                    problems.append(f'{ch.topic}: offered_qos_profiles {qos!r}')
            stats = summary.statistics
            n = sum(len(s['messages']) for s in topics.values())
            if stats is None or stats.message_count != n:
                problems.append(f'statistics {stats}')
            md = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
            if len(md) != 1:
                problems.append('no rosbag2 metadata record')
            else:
                info = YAML(typ='safe').load(md[0].metadata['serialized_metadata'])['rosbag2_bagfile_information']
                if info['version'] != 9 or info['message_count'] != n or info['storage_identifier'] != 'mcap':
                    problems.append(f'rosbag2 metadata {info}')
                for t in info['topics_with_message_count']:
                    tm = t['topic_metadata']
                    if tm['type_description_hash'] != topics[tm['name']]['hash']:
                        problems.append(f'metadata hash of {tm["name"]}')
        report(not problems, 'channel metadata (RIHS01 = rosbags hash_rihs01, QoS YAML), statistics, rosbag2 metadata v9', '; '.join(problems[:5]))
    except Exception as exc:  # noqa: BLE001
        report(False, 'channel metadata, statistics, rosbag2 metadata', repr(exc))

    # Hashes of every definition against rosbags (ours from .msg, std from its kilted store).
    problems = [f'{n}: ours {h} rosbags {ts.hash_rihs01(n)}' for n, h in expected['hashes'].items() if ts.hash_rihs01(n) != h]
    report(not problems, f'RIHS01 of all {len(expected["hashes"])} definitions = rosbags hash_rihs01 (kilted store for std types)', '; '.join(problems[:3]))


def check_rosbags_written_bag(args, ts):
    name = 'our reader decodes a PulseArrival bag written by rosbags'
    try:
        out = Path(args.workdir) / 'rosbags_arrivals'
        if out.exists():
            for p in out.iterdir():
                p.unlink()
            out.rmdir()
        PA = ts.types['pulsar_nav_msgs/msg/PulseArrival']
        CR = ts.types['pulsar_nav_msgs/msg/ClockReading']
        H = ts.types['std_msgs/msg/Header']
        T = ts.types['builtin_interfaces/msg/Time']
        want = []
        with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conn = w.add_connection('/pulsar_nav/arrivals', PA.__msgtype__, typestore=ts)
            for i in range(30):
                m = PA(
                    header=H(stamp=T(sec=1_750_000_000 + i, nanosec=999_999_999 - i), frame_id='rx'),
                    source_id=f'J{i % 4}',
                    clock=CR(sec=2_592_000 * (-1 if i == 7 else 1) + i, attos=10**18 - 1 - i * 987_654_321_987),
                    has_pulse_number=i % 2 == 1,
                    pulse_number=(-(2**63) + i) if i % 2 else 0,
                    sigma_s=1e-7 / (i + 1),
                )
                lt = 1_750_000_000_000_000_000 + i * 1_000_000
                w.write(conn, lt, ts.serialize_cdr(m, PA.__msgtype__))
                want.append((lt, m))
        res = subprocess.run([args.read_bag, str(out)], capture_output=True, text=True, timeout=60)
        if res.returncode != 0:
            report(False, name, f'read_bag exited {res.returncode}: {res.stderr.strip()}')
            return
        lines = [json.loads(x) for x in res.stdout.splitlines()]
        problems = []
        if len(lines) != len(want):
            problems.append(f'{len(lines)} messages, expected {len(want)}')
        for line, (lt, m) in zip(lines, want):
            if line['log_time'] != lt or line['type'] != PA.__msgtype__:
                problems.append(f'log time/type {line["log_time"]} {line["type"]}')

            class Obj:
                pass

            def to_obj(v):
                if isinstance(v, dict):
                    o = Obj()
                    for k, x in v.items():
                        setattr(o, k, to_obj(x))
                    return o
                return v

            # Compare rosbags' message (as expected) with our decoded JSON.
            exp = {
                'header': {'stamp': {'sec': m.header.stamp.sec, 'nanosec': m.header.stamp.nanosec}, 'frame_id': m.header.frame_id},
                'source_id': m.source_id,
                'clock': {'sec': m.clock.sec, 'attos': m.clock.attos},
                'has_pulse_number': m.has_pulse_number,
                'pulse_number': m.pulse_number,
                'sigma_s': m.sigma_s,
            }
            d = diff(exp, to_obj(line['msg']))
            if d:
                problems.append(d)
        report(not problems, name, '; '.join(problems[:5]))
    except Exception as exc:  # noqa: BLE001
        report(False, name, repr(exc))


def read_ours(read_bag, bag):
    """Our reader's view of a bag: {(topic, log_time, k): (type, msg JSON)}."""
    res = subprocess.run([read_bag, str(bag)], capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        raise RuntimeError(f'read_bag {bag} exited {res.returncode}: {res.stderr.strip()}')
    out = {}
    seen = {}
    for line in res.stdout.splitlines():
        m = json.loads(line)
        k = (m['topic'], m['log_time'])
        n = seen.get(k, 0)
        seen[k] = n + 1
        out[(m['topic'], m['log_time'], n)] = (m['type'], m['msg'])
    return out


def compare_decoded(ours, items):
    """items: iterable of (topic, log_time, type, obj) in any order."""
    problems = []
    seen = {}
    n = 0
    types = {}
    for topic, lt, ty, obj in items:
        k = (topic, lt)
        i = seen.get(k, 0)
        seen[k] = i + 1
        n += 1
        exp = ours.get((topic, lt, i))
        if exp is None:
            problems.append(f'{topic} at {lt}: not in our reading')
            continue
        if exp[0] != ty:
            problems.append(f'{topic}: type {ty} != {exp[0]}')
        d = diff(exp[1], obj)
        if d:
            problems.append(f'{topic} at {lt}: {d}')
        types[ty] = types.get(ty, 0) + 1
        if len(problems) > 5:
            break
    if n != len(ours):
        problems.append(f'{n} messages decoded, we read {len(ours)}')
    return problems, types


def check_our_bags(args):
    """Every topic of our fixture and solve-output bags, decoded by rosbags and by
    mcap-ros2-support from the schemas in the bag, equals our own reading."""
    for bag in args.our_bag:
        name = Path(bag).name
        try:
            ours = read_ours(args.read_bag, bag)
        except Exception as exc:  # noqa: BLE001
            report(False, f'{name}: our reader', repr(exc))
            continue
        try:
            def rosbags_items():
                with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
                    for conn, lt, raw in reader.messages():
                        yield conn.topic, lt, conn.msgtype, reader.deserialize(raw, conn.msgtype)
            problems, types = compare_decoded(ours, rosbags_items())
            detail = '; '.join(problems[:5]) if problems else ', '.join(f'{v} {k}' for k, v in sorted(types.items()))
            report(not problems, f'rosbags decodes every message of {name} to our values', detail)
        except Exception as exc:  # noqa: BLE001
            report(False, f'rosbags decodes every message of {name} to our values', repr(exc))
        try:
            def mcap_items():
                with open(bag, 'rb') as f:
                    reader = make_reader(f, decoder_factories=[DecoderFactory()])
                    for schema, channel, message, obj in reader.iter_decoded_messages(log_time_order=False):
                        yield channel.topic, message.log_time, schema.name, obj
            problems, types = compare_decoded(ours, mcap_items())
            detail = '; '.join(problems[:5]) if problems else ', '.join(f'{v} {k}' for k, v in sorted(types.items()))
            report(not problems, f'mcap-ros2-support decodes every message of {name} to our values', detail)
        except Exception as exc:  # noqa: BLE001
            report(False, f'mcap-ros2-support decodes every message of {name} to our values', repr(exc))


def check_rosbags_bag_solves(args, ts):
    """A SourceSet + PulseArrival bag written by rosbags (re-serialised from the
    first 12 s of a fixture) is solved by our `solve` exactly as the original."""
    name = 'our solve reads a rosbags-written SourceSet + PulseArrival bag and gives the same fixes'
    try:
        src = Path(args.solve_source)
        out = Path(args.workdir) / 'rosbags_solve'
        if out.exists():
            for p in out.iterdir():
                p.unlink()
            out.rmdir()
        cut = 12 * 10**9
        with AnyReader([src], default_typestore=get_typestore(Stores.EMPTY)) as reader, \
                Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {}
            n = 0
            for conn, lt, raw in reader.messages():
                if lt > cut or conn.msgtype not in ('pulsar_nav_msgs/msg/SourceSet', 'pulsar_nav_msgs/msg/PulseArrival'):
                    continue
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic not in conns:
                    topic = '/rx/arrivals' if conn.msgtype.endswith('PulseArrival') else '/rx/sources'
                    conns[conn.topic] = w.add_connection(topic, conn.msgtype, typestore=ts)
                w.write(conns[conn.topic], lt, ts.serialize_cdr(msg, conn.msgtype))
                n += 1
        flags = ['--method', 'octet', '--fix-interval-s', '0.25']
        mcaps = sorted(out.glob('*.mcap'))
        fixes_a = Path(args.workdir) / 'solve_rosbags.mcap'
        fixes_b = Path(args.workdir) / 'solve_ours.mcap'
        # The same first 12 s, as written by our simulate (via our own solve on the source).
        for bag, dest in ((out, fixes_a), (src, fixes_b)):
            res = subprocess.run([args.pulsar_nav, 'solve', str(bag), '-o', str(dest), *flags],
                                 capture_output=True, text=True, timeout=600)
            if res.returncode != 0:
                raise RuntimeError(f'solve {bag} exited {res.returncode}: {res.stderr.strip()}')
        a = read_ours(args.read_bag, fixes_a)
        b = read_ours(args.read_bag, fixes_b)
        fa = [v[1] for k, v in sorted(a.items()) if v[0] == 'pulsar_nav_msgs/msg/NavFix']
        fb = {v[1]['epoch']['sec'] * 10**18 + v[1]['epoch']['attos']: v[1] for k, v in b.items() if v[0] == 'pulsar_nav_msgs/msg/NavFix'}
        problems = []
        if len(mcaps) != 1:
            problems.append(f'{len(mcaps)} mcap files in the rosbags bag')
        if len(fa) < 40:
            problems.append(f'only {len(fa)} fixes from {n} messages')
        # Fixes at the same epochs are identical until the end of the cut, where
        # the shorter bag's last windows close early.
        same = 0
        for f in fa:
            e = f['epoch']['sec'] * 10**18 + f['epoch']['attos']
            if e > (12 - 1) * 10**18:
                continue
            g = fb.get(e)
            if g is None:
                problems.append(f'no fix at epoch {e} in the original')
                continue
            if json.dumps(f, sort_keys=True) != json.dumps(g, sort_keys=True):
                problems.append(f'fix at epoch {e} differs')
            same += 1
        report(not problems and same >= 40, name, '; '.join(problems[:3]) if problems else f'{same} identical fixes from {n} messages')
    except Exception as exc:  # noqa: BLE001
        report(False, name, repr(exc))


def check_beacon_fields(args):
    """The beacon fields of SourceSet as rosbags decodes them from the bags'
    own schemas: bags/lunar.mcap has four KIND_BEACON sources with one Kepler
    BeaconDef each, the pulsar bags KIND_PULSAR sources without one; and a
    v1 bag (beacons as text) is read by our reader as the same beacons."""
    name = 'SourceDef.kind / BeaconDef in our bags, as rosbags decodes them'
    try:
        consts = {}
        for ty in ('SourceDef', 'BeaconDef'):
            text = (Path(args.msg_dir) / f'{ty}.msg').read_text()
            for c in get_types_from_msg(text, f'pulsar_nav_msgs/msg/{ty}')[f'pulsar_nav_msgs/msg/{ty}'][0]:
                consts[c[0]] = c[2]
        problems = []
        seen = {}
        for bag in args.our_bag:
            with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
                for conn, lt, raw in reader.messages():
                    if conn.msgtype != 'pulsar_nav_msgs/msg/SourceSet':
                        continue
                    m = reader.deserialize(raw, conn.msgtype)
                    nb = 0
                    for sd in m.sources:
                        if sd.kind == consts['KIND_BEACON']:
                            nb += 1
                            if len(sd.beacon) != 1 or sd.f0_hz_text != '' or abs(sd.f0_hz * sd.beacon[0].period_s - 1) > 1e-15:
                                problems.append(f'{Path(bag).name}: {sd.name}: beacon {len(sd.beacon)}, f0 {sd.f0_hz_text!r}')
                        elif sd.kind == consts['KIND_PULSAR']:
                            if len(sd.beacon) != 0 or float(sd.f0_hz_text) <= 0:
                                problems.append(f'{Path(bag).name}: {sd.name}: a pulsar with {len(sd.beacon)} BeaconDef')
                        else:
                            problems.append(f'{Path(bag).name}: {sd.name}: kind {sd.kind}')
                    seen[Path(bag).name] = (len(m.sources), nb, m)
        lunar = seen.get('lunar.mcap')
        if lunar is None or lunar[:2] != (4, 4):
            problems.append(f'lunar.mcap: (sources, beacons) {lunar and lunar[:2]}, expected (4, 4)')
        else:
            for sd in lunar[2].sources:
                b = sd.beacon[0]
                if (b.worldline, b.central_naif_id, b.e, b.period_s, b.delays) != (consts['WORLDLINE_KEPLER'], 301, 0.6, 1e-3, consts['DELAYS_CISLUNAR']):
                    problems.append(f'lunar.mcap: {sd.name}: {(b.worldline, b.central_naif_id, b.e, b.period_s, b.delays)}')
        pulsar_bags = [k for k, v in seen.items() if v[1] == 0]
        if len(pulsar_bags) < 4:
            problems.append(f'only {len(pulsar_bags)} pulsar-only SourceSet bags')
        report(not problems, name, '; '.join(problems[:5]) if problems else f'lunar.mcap: 4 Kepler beacons about NAIF 301; {len(pulsar_bags)} pulsar bags: KIND_PULSAR, no BeaconDef')
    except Exception as exc:  # noqa: BLE001
        report(False, name, repr(exc))
    if not args.legacy_bag:
        return
    name = 'a v1 bag (beacons as text in pepoch_mjd): our reader gives the same sources as BeaconDefs'
    try:
        with AnyReader([Path(args.legacy_bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
            v1 = [reader.deserialize(raw, c.msgtype) for c, lt, raw in reader.messages() if c.msgtype == 'pulsar_nav_msgs/msg/SourceSet']
        ours = [v[1] for k, v in read_ours(args.read_bag, args.legacy_bag).items() if v[0] == 'pulsar_nav_msgs/msg/SourceSet']
        problems = []
        if len(v1) != 1 or len(ours) != 1:
            problems.append(f'{len(v1)} / {len(ours)} SourceSets')
        else:
            for a, b in zip(v1[0].sources, ours[0]['sources']):
                if hasattr(a, 'kind') or not a.pepoch_mjd.startswith('beacon/1 kepler body=moon'):
                    problems.append(f'{a.name}: not v1 text in the bag')
                if (b['name'], b['kind'], len(b['beacon']), b['f0_hz'], list(b['direction_icrs'])) != (a.name, consts['KIND_BEACON'], 1, a.f0_hz, list(a.direction_icrs)):
                    problems.append(f'{a.name}: ours {b["name"]} kind {b["kind"]}')
                # The text's numbers are the BeaconDef's.
                words = dict(w.split('=', 1) for w in a.pepoch_mjd.split()[2:])
                d = b['beacon'][0]
                if (float(words['a_m']), float(words['e']), float(words['period_s'])) != (d['a_m'], d['e'], d['period_s']):
                    problems.append(f'{a.name}: text {words["a_m"]} {words["e"]} vs BeaconDef {d["a_m"]} {d["e"]}')
        report(not problems, name, '; '.join(problems[:3]) if problems else f'{len(v1[0].sources)} beacons')
    except Exception as exc:  # noqa: BLE001
        report(False, name, repr(exc))


def check_colcon_hashes(args, expected, ts):
    name = 'RIHS01 in the colcon-built share/pulsar_nav_msgs/msg/*.json = ours = rosbags'
    share = Path(args.install) / 'share' / 'pulsar_nav_msgs' / 'msg'
    files = sorted(share.glob('*.json'))
    problems = []
    ours = {n: h for n, h in expected['hashes'].items() if n.startswith('pulsar_nav_msgs/')}
    if len(files) != len(ours):
        problems.append(f'{len(files)} json files for {len(ours)} types')
    for f in files:
        data = json.loads(f.read_text())
        tn = f'pulsar_nav_msgs/msg/{f.stem}'
        built = {h['type_name']: h['hash_string'] for h in data['type_hashes']}
        if built.get(tn) != ours.get(tn) or built.get(tn) != ts.hash_rihs01(tn):
            problems.append(f'{tn}: built {built.get(tn)} ours {ours.get(tn)} rosbags {ts.hash_rihs01(tn)}')
        # The hashes of the referenced standard types, as rosidl computed them.
        for dep, h in built.items():
            if dep in expected['hashes'] and expected['hashes'][dep] != h:
                problems.append(f'{dep} (via {tn}): built {h} ours {expected["hashes"][dep]}')
    report(not problems and bool(files), name, '; '.join(problems[:3]))
    if args.ros_venv:
        problems = []
        n = 0
        for tn, h in expected['hashes'].items():
            pkg, _, ty = tn.split('/')
            f = Path(args.ros_venv) / 'share' / pkg / 'msg' / f'{ty}.json'
            if not f.exists():
                continue
            n += 1
            built = {x['type_name']: x['hash_string'] for x in json.loads(f.read_text())['type_hashes']}
            if built.get(tn) != h:
                problems.append(f'{tn}: wheel {built.get(tn)} ours {h}')
        report(not problems and n > 0, f'RIHS01 of {n} standard types = the ROS 2 wheels\' share/*/msg/*.json', '; '.join(problems[:3]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--bag', required=True)
    ap.add_argument('--expected', required=True)
    ap.add_argument('--read-bag', required=True)
    ap.add_argument('--msg-dir', required=True)
    ap.add_argument('--workdir', required=True)
    ap.add_argument('--install')
    ap.add_argument('--ros-venv')
    ap.add_argument('--our-bag', action='append', default=[], help='a bag of ours whose every message both libraries must decode to our values')
    ap.add_argument('--legacy-bag', help='a bag with the v1 SourceSet layout (beacons as text)')
    ap.add_argument('--pulsar-nav', help='the pulsar-nav binary (for the solve check)')
    ap.add_argument('--solve-source', help='a simulated arrivals bag to re-write with rosbags and solve')
    args = ap.parse_args()
    expected = json.loads(Path(args.expected).read_text())
    ts = our_typestore(args.msg_dir)
    check_written_bag(args, expected, ts)
    check_rosbags_written_bag(args, ts)
    check_our_bags(args)
    check_beacon_fields(args)
    if args.pulsar_nav and args.solve_source:
        check_rosbags_bag_solves(args, ts)
    if args.install:
        check_colcon_hashes(args, expected, ts)
    else:
        print('SKIP: colcon-built hashes (no --install given)')
    print(f'peers: {len(PASSED)} passed, {len(FAILED)} failed')
    return 1 if FAILED else 0


if __name__ == '__main__':
    sys.exit(main())
