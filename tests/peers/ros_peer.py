"""rclpy peers of the pulsar-nav node (driven by scripts/peers/ros.sh, which
runs every DDS process inside a private network namespace with only lo).

  ros_peer.py echo   --fixture DIR --out OUT.json [--expect N] [--timeout S]
      subscribes ~/fix, ~/odom, ~/fix_detail and /diagnostics of /pulsar_nav,
      prints the first message of each as YAML (like `ros2 topic echo`), and
      writes everything received to OUT.json.
      --events also records /parameter_events of /pulsar_nav (asking for
      TransientLocal, so the start-up event is received), --tf also /tf.
  ros_peer.py publish --fixture DIR [--rate R]
      publishes the fixture's arrivals as pulsar_nav_msgs/PulseArrival
      (Reliable), as fast as possible or R times the recorded pace.
  ros_peer.py params --fixture DIR --out OUT.json [--after N]
      a parameter client: list, get, describe, a good set, a bad set (which
      must be rejected with its reason), then, once it has received N
      fixes, drops a source with `sources.exclude`
      (set_parameters_atomically).
  ros_peer.py qos --out OUT.json [--timeout S]
      with a best-effort override on ~/fix: one best-effort and one reliable
      subscriber of ~/fix (and a reliable ~/fix_detail for the count); the
      best-effort one must receive every fix, the reliable one none, with
      rclpy's incompatible-QoS event naming RELIABILITY.
  ros_peer.py cli_echo_check --fixture DIR --out CLI.yaml --echo ECHO.json
      `pulsar-nav echo /pulsar_nav/fix --once` printed one fix that rclpy
      also received.
  ros_peer.py msgs --fixture DIR
      no DDS: the rosidl-generated SourceSet/SourceDef/BeaconDef/DoubleDouble
      of this distribution: their constants, the bound of SourceDef.beacon,
      and rclpy's deserialization of bags/lunar.mcap's SourceSet (our CDR,
      DIR/lunar_source_set.jsonl from read_bag --cdr) field by field equal
      to our reading, and rclpy's re-serialization byte-identical to ours.
  ros_peer.py check  --fixture DIR --echo ECHO.json [--params PARAMS.json]
                     [--dropped NAME] [--tf] [--events]
      compares what echo received with the offline solve (offline.json);
      --tf: one transform per OK fix, equal to it; --events (with --params):
      one start-up event declaring every parameter, then one event per
      accepted change and none for a refused one.
"""

import argparse
import json
import math
import sys
import time


def yaml_of(msg, indent=0):
    """A message as YAML, in the style of `ros2 topic echo`."""
    pad = "  " * indent
    out = []
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            out.append(f"{pad}{name}:")
            out.append(yaml_of(v, indent + 1))
        elif isinstance(v, (list, tuple)) or type(v).__name__ == "ndarray" or type(v).__name__ == "array":
            items = list(v)
            if items and hasattr(items[0], "get_fields_and_field_types"):
                out.append(f"{pad}{name}:")
                for it in items:
                    lines = yaml_of(it, 0).split("\n")
                    out.append(f"{pad}- {lines[0]}")
                    out.extend(f"{pad}  {l}" for l in lines[1:])
            else:
                out.append(f"{pad}{name}:")
                for it in items:
                    out.append(f"{pad}- {it}")
                if not items:
                    out[-1] = f"{pad}{name}: []"
        elif isinstance(v, bytes):
            out.append(f"{pad}{name}: {int.from_bytes(v, 'little')}")
        else:
            out.append(f"{pad}{name}: {v!r}" if isinstance(v, str) else f"{pad}{name}: {v}")
    return "\n".join(out)


def qos(depth=1000):
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy

    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
        durability=DurabilityPolicy.VOLATILE,
    )


def wait_matched(rclpy, node, subs, ready, timeout=30.0):
    """Spins until every subscription in `subs` is matched to a publisher
    (a fixed pause raced the publisher on a slow machine), then writes
    `ready` for the script to start publishing. Messages that arrive
    meanwhile go to the callbacks as usual."""
    def matched(s):
        if hasattr(s, "get_publisher_count"):
            return s.get_publisher_count() > 0
        return node.count_publishers(s.topic_name) > 0
    t_end = time.time() + timeout
    while not all(matched(s) for s in subs) and time.time() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    if not all(matched(s) for s in subs):
        print(f"FAIL: not matched within {timeout} s: "
              f"{[s.topic_name for s in subs if not matched(s)]}", flush=True)
    if ready:
        with open(ready, "w") as f:
            f.write("ready\n")


def cmd_echo(a):
    import rclpy
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from diagnostic_msgs.msg import DiagnosticArray
    from pulsar_nav_msgs.msg import NavFix

    rclpy.init()
    node = rclpy.create_node("echo_peer")
    got = {"fix": [], "odom": [], "fix_detail": [], "diagnostics": [], "tf": [], "events": []}
    printed = set()

    def cb(key):
        def f(m):
            if key not in printed:
                printed.add(key)
                print(f"--- {key}\n{yaml_of(m)}\n---", flush=True)
            if key == "fix":
                got[key].append({"stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
                                 "frame_id": m.header.frame_id,
                                 "x": m.pose.pose.position.x, "y": m.pose.pose.position.y,
                                 "z": m.pose.pose.position.z, "qw": m.pose.pose.orientation.w,
                                 "cov": list(m.pose.covariance)})
            elif key == "odom":
                got[key].append({"x": m.pose.pose.position.x, "vx": m.twist.twist.linear.x,
                                 "vy": m.twist.twist.linear.y, "vz": m.twist.twist.linear.z,
                                 "child": m.child_frame_id, "tcov": list(m.twist.covariance)})
            elif key == "fix_detail":
                got[key].append({"epoch_sec": m.epoch.sec, "epoch_attos": m.epoch.attos,
                                 "x": m.x, "y": m.y, "z": m.z, "vx": m.vx, "vy": m.vy, "vz": m.vz,
                                 "t": m.t.sec + m.t.frac, "gdop": m.gdop, "pdop": m.pdop,
                                 "status": m.status, "status_reason": m.status_reason,
                                 "sources": [[s.source_id, s.used] for s in m.sources],
                                 "frame_id": m.header.frame_id, "origin": int(m.origin),
                                 "origin_clock": [m.origin_clock.sec, m.origin_clock.attos],
                                 "cov": list(m.covariance)})
            elif key == "tf":
                got[key].append([{"stamp": [t.header.stamp.sec, t.header.stamp.nanosec],
                                  "frame_id": t.header.frame_id, "child": t.child_frame_id,
                                  "x": t.transform.translation.x, "y": t.transform.translation.y,
                                  "z": t.transform.translation.z, "qw": t.transform.rotation.w}
                                 for t in m.transforms])
            elif key == "events":
                if m.node == "/pulsar_nav":
                    got[key].append({"new": [p.name for p in m.new_parameters],
                                     "changed": [[p.name, p.value.type] for p in m.changed_parameters],
                                     "deleted": [p.name for p in m.deleted_parameters],
                                     "t": time.time()})
            else:
                got[key].append([{"name": s.name, "level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
                                  "message": s.message,
                                  "values": {kv.key: kv.value for kv in s.values}} for s in m.status])
        return f

    subs = [
        node.create_subscription(PoseWithCovarianceStamped, "/pulsar_nav/fix", cb("fix"), qos()),
        node.create_subscription(Odometry, "/pulsar_nav/odom", cb("odom"), qos()),
        node.create_subscription(NavFix, "/pulsar_nav/fix_detail", cb("fix_detail"), qos()),
        node.create_subscription(DiagnosticArray, "/diagnostics", cb("diagnostics"), qos(100)),
    ]
    if a.tf:
        from tf2_msgs.msg import TFMessage

        subs.append(node.create_subscription(TFMessage, "/tf", cb("tf"), qos(100)))
    if a.events:
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.qos import DurabilityPolicy

        q = qos(1000)
        q.durability = DurabilityPolicy.TRANSIENT_LOCAL
        subs.append(node.create_subscription(ParameterEvent, "/parameter_events", cb("events"), q))
    wait_matched(rclpy, node, subs, a.ready)
    deadline = time.time() + a.timeout
    done_at = None
    while time.time() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        if a.expect and len(got["fix_detail"]) >= a.expect and done_at is None:
            done_at = time.time()
        if done_at is not None and time.time() > done_at + a.settle:
            break
    with open(a.out, "w") as f:
        json.dump(got, f)
    print(f"echo: {len(got['fix_detail'])} fix_detail, {len(got['fix'])} fix, "
          f"{len(got['odom'])} odom, {len(got['diagnostics'])} diagnostics, "
          f"{len(got['tf'])} tf, {len(got['events'])} parameter events", flush=True)
    node.destroy_node()
    rclpy.shutdown()


def cmd_publish(a):
    import rclpy
    from pulsar_nav_msgs.msg import PulseArrival

    rows = [json.loads(l) for l in open(f"{a.fixture}/arrivals.jsonl")]
    rclpy.init()
    node = rclpy.create_node("arrival_peer")
    pub = node.create_publisher(PulseArrival, "/pulse_arrivals", qos(100000))
    t_end = time.time() + 20
    while pub.get_subscription_count() == 0 and time.time() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    if pub.get_subscription_count() == 0:
        print("FAIL: the node never subscribed /pulse_arrivals", flush=True)
        sys.exit(1)
    time.sleep(0.5)
    start = time.time()
    t0 = rows[0]["sec"] + rows[0]["attos"] * 1e-18
    for r in rows:
        if a.rate > 0:
            due = (r["sec"] + r["attos"] * 1e-18 - t0) / a.rate
            while time.time() - start < due:
                time.sleep(0.001)
        m = PulseArrival()
        m.header.frame_id = "receiver"
        m.source_id = r["source_id"]
        m.clock.sec = r["sec"]
        m.clock.attos = r["attos"]
        m.has_pulse_number = r["has_pulse_number"]
        m.pulse_number = r["pulse_number"]
        m.sigma_s = r["sigma_s"]
        pub.publish(m)
    # Bad messages: unknown source, NaN sigma, a duplicate; the node must
    # count them and carry on.
    for sid, sigma in (("NOT-A-PULSAR", 1e-7), (rows[-1]["source_id"], float("nan"))):
        m = PulseArrival()
        m.source_id = sid
        m.clock.sec = rows[-1]["sec"]
        m.clock.attos = rows[-1]["attos"]
        m.sigma_s = sigma
        pub.publish(m)
    # Stay until the node has acknowledged every message (Reliable), then a
    # little longer; a fixed pause alone could drop the tail.
    from rclpy.duration import Duration

    try:
        if not pub.wait_for_all_acked(Duration(seconds=60)):
            print("publish: not every arrival was acknowledged within 60 s", flush=True)
    except Exception as e:  # an RMW without the call
        print(f"publish: wait_for_all_acked unavailable ({e})", flush=True)
    end = time.time() + 2.0
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f"publish: sent {len(rows)} arrivals + 2 bad ones", flush=True)
    node.destroy_node()
    rclpy.shutdown()


def cmd_params(a):
    import rclpy
    from rcl_interfaces.srv import (ListParameters, GetParameters, DescribeParameters,
                                    SetParameters, SetParametersAtomically)
    from rcl_interfaces.msg import Parameter, ParameterValue, ParameterType

    rclpy.init()
    node = rclpy.create_node("param_peer")
    tgt = "/pulsar_nav"

    def call(srv, name, req):
        c = node.create_client(srv, f"{tgt}/{name}")
        if not c.wait_for_service(timeout_sec=20.0):
            raise SystemExit(f"FAIL: service {tgt}/{name} not available")
        fut = c.call_async(req)
        rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
        if fut.result() is None:
            raise SystemExit(f"FAIL: {name} got no response")
        return fut.result()

    def pv(kind, value):
        v = ParameterValue()
        if kind == "double":
            v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
        elif kind == "integer":
            v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
        elif kind == "string":
            v.type, v.string_value = ParameterType.PARAMETER_STRING, value
        elif kind == "string[]":
            v.type, v.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, value
        return v

    out = {}
    r = call(ListParameters, "list_parameters", ListParameters.Request())
    out["list"] = list(r.result.names)
    names = ["solver.window_s", "solver.degree", "sources.names", "frame_id"]
    r = call(GetParameters, "get_parameters", GetParameters.Request(names=names))
    out["get"] = {
        "solver.window_s": r.values[0].double_value,
        "solver.degree": r.values[1].integer_value,
        "sources.names": list(r.values[2].string_array_value),
        "frame_id": r.values[3].string_value,
    }
    r = call(DescribeParameters, "describe_parameters", DescribeParameters.Request(names=["solver.degree", "solver.window_s"]))
    out["describe"] = [{"name": d.name, "type": d.type, "description": d.description,
                        "int_range": [[x.from_value, x.to_value] for x in d.integer_range],
                        "float_range": [[x.from_value, x.to_value] for x in d.floating_point_range]}
                       for d in r.descriptors]
    good = Parameter(name="diagnostics.hardware_id", value=pv("string", "rx-1"))
    bad = Parameter(name="solver.window_s", value=pv("double", -5.0))
    badtype = Parameter(name="solver.degree", value=pv("string", "two"))
    r = call(SetParameters, "set_parameters", SetParameters.Request(parameters=[good, bad, badtype]))
    out["set"] = [[x.successful, x.reason] for x in r.results]
    r = call(GetParameters, "get_parameters", GetParameters.Request(names=["solver.window_s", "diagnostics.hardware_id"]))
    out["after_set"] = [r.values[0].double_value, r.values[1].string_value]
    # A change that leaves too few sources is rejected as a whole.
    srcs = out["get"]["sources.names"]
    r = call(SetParametersAtomically, "set_parameters_atomically", SetParametersAtomically.Request(
        parameters=[Parameter(name="sources.exclude", value=pv("string[]", srcs[:3]))]))
    out["too_few"] = [r.result.successful, r.result.reason]
    # Drop the source mid-stream: only after the node has published
    # `--after` fixes (counted here, so the change lands mid-stream however
    # loaded the machine is), and well before the data end.
    from pulsar_nav_msgs.msg import NavFix

    seen = []
    sub = node.create_subscription(NavFix, f"{tgt}/fix_detail", lambda m: seen.append(1), qos())
    t_end = time.time() + 60
    while len(seen) < a.after and time.time() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_subscription(sub)
    out["fixes_before_drop"] = len(seen)
    r = call(SetParametersAtomically, "set_parameters_atomically", SetParametersAtomically.Request(
        parameters=[Parameter(name="sources.exclude", value=pv("string[]", [a.drop]))]))
    out["drop"] = [r.result.successful, r.result.reason, time.time()]
    with open(a.out, "w") as f:
        json.dump(out, f)
    print(f"params: {json.dumps(out['set'])} drop={out['drop'][:2]}", flush=True)
    node.destroy_node()
    rclpy.shutdown()


def cmd_qos(a):
    import rclpy
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import ReliabilityPolicy
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from pulsar_nav_msgs.msg import NavFix

    rclpy.init()
    node = rclpy.create_node("qos_peer")
    got = {"best_effort": 0, "reliable": 0, "detail": 0, "incompatible": []}

    def count(k):
        def f(_m):
            got[k] += 1
        return f

    be = qos()
    be.reliability = ReliabilityPolicy.BEST_EFFORT
    s_be = node.create_subscription(PoseWithCovarianceStamped, "/pulsar_nav/fix", count("best_effort"), be)
    ev = SubscriptionEventCallbacks(
        incompatible_qos=lambda e: got["incompatible"].append(int(e.last_policy_kind)))
    node.create_subscription(PoseWithCovarianceStamped, "/pulsar_nav/fix", count("reliable"), qos(),
                             event_callbacks=ev)
    s_detail = node.create_subscription(NavFix, "/pulsar_nav/fix_detail", count("detail"), qos())
    # The reliable one never matches the best-effort publisher: not waited for.
    wait_matched(rclpy, node, [s_be, s_detail], a.ready)
    deadline = time.time() + a.timeout
    done_at = None
    while time.time() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        if a.expect and got["detail"] >= a.expect and done_at is None:
            done_at = time.time()
        if done_at is not None and time.time() > done_at + a.settle:
            break
    with open(a.out, "w") as f:
        json.dump(got, f)
    print(f"qos: {got}", flush=True)
    node.destroy_node()
    rclpy.shutdown()


def cmd_qos_check(a):
    from rclpy.qos import QoSPolicyKind

    g = json.load(open(a.echo))
    fails = []

    def ok(cond, what):
        print(("PASS: " if cond else "FAIL: ") + what, flush=True)
        if not cond:
            fails.append(what)

    ok(g["detail"] > 0 and g["best_effort"] == g["detail"],
       f"best-effort ~/fix subscriber received {g['best_effort']} of {g['detail']} fixes")
    ok(g["reliable"] == 0, f"reliable ~/fix subscriber received {g['reliable']} (must not match)")
    ok(int(QoSPolicyKind.RELIABILITY) in g["incompatible"],
       f"rclpy reports the reliable subscriber's requested QoS incompatible (policies {g['incompatible']})")
    if fails:
        sys.exit(1)


def cmd_cli_echo_check(a):
    """`pulsar-nav echo /pulsar_nav/fix --once` printed one fix, in
    `ros2 topic echo`'s YAML, equal to one the rclpy echo received."""
    text = open(a.out).read()
    fixes = json.load(open(a.echo))["fix"]
    lines = text.splitlines()
    docs = [l for l in lines if l == "---"]
    vals = {}
    path = []
    for l in lines:
        if l == "---" or l.lstrip().startswith("- "):
            continue
        depth = (len(l) - len(l.lstrip())) // 2
        k, _, v = l.strip().partition(":")
        path = path[:depth] + [k]
        if v.strip():
            vals[".".join(path)] = v.strip()
    ok_ = (len(docs) == 1 and lines[-1] == "---" and vals.get("header.frame_id") == "icrs"
           and any(float(vals.get("pose.pose.position.x", "nan")) == f["x"]
                   and float(vals.get("pose.pose.position.z", "nan")) == f["z"]
                   and [int(vals["header.stamp.sec"]), int(vals["header.stamp.nanosec"])] == f["stamp"]
                   for f in fixes)
           and sum(1 for l in lines if l.startswith("  - ")) == 36)
    print(("PASS: " if ok_ else "FAIL: ") + "pulsar-nav echo /pulsar_nav/fix --once printed one fix "
          f"(stamp {vals.get('header.stamp.sec')}.{vals.get('header.stamp.nanosec')}, "
          f"x {vals.get('pose.pose.position.x')}) equal to one rclpy received", flush=True)
    if not ok_:
        print(text)
        sys.exit(1)


def cmd_check(a):
    off = json.load(open(f"{a.fixture}/{'offline_relative' if a.relative else 'offline'}.json"))
    echo = json.load(open(a.echo))
    fails = []

    def ok(cond, what):
        print(("PASS: " if cond else "FAIL: ") + what, flush=True)
        if not cond:
            fails.append(what)

    offline = {(f["epoch_sec"], f["epoch_attos"]): f for f in off["fixes"]}
    det = echo["fix_detail"]
    ok(len(det) > 0, f"received {len(det)} fix_detail messages")
    before = [d for d in det if len(d["sources"]) == 6]
    after = [d for d in det if len(d["sources"]) != 6]
    worst = 0.0
    matched = 0
    for d in before:
        o = offline.get((d["epoch_sec"], d["epoch_attos"]))
        if o is None:
            continue
        matched += 1
        for k in ("x", "y", "z", "vx", "vy", "vz", "gdop"):
            worst = max(worst, abs(d[k] - o[k]) / max(abs(o[k]), 1e-300))
    if a.dropped:
        ok(matched >= 5, f"{matched} six-source fixes matched offline epochs before the change")
    else:
        # Trailing: solve flushes the last epoch(s) at the end of the data;
        # a live node waits for arrivals past them.
        ok(matched >= len(off["fixes"]) - 2, f"{matched} of {len(off['fixes'])} offline fixes received (all but at most the last two)")
    ok(worst <= 1e-9, f"fix_detail equals the offline solve (worst relative difference {worst:.3g})")
    fix = echo["fix"]
    ok(len(fix) == len(det), f"~/fix count {len(fix)} equals ~/fix_detail count {len(det)}")
    want = ("icrs_first_reception", 1) if a.relative else ("icrs", 0)
    frames = {(d["frame_id"], d["origin"]) for d in det} | {(f["frame_id"], want[1]) for f in fix}
    ok(frames == {want}, f"fix_detail and fix frame ids and origin {sorted(frames)} are {want}")
    if a.relative:
        clocks = {tuple(d["origin_clock"]) for d in det}
        ok(len(clocks) == 1 and clocks != {(0, 0)}, f"one first-reception clock in every relative fix: {sorted(clocks)}")
    if fix and det:
        ok(fix[0]["x"] == det[0]["x"] and fix[0]["cov"][0] == det[0]["cov"][5]
           and fix[0]["cov"][21] == -1.0 and fix[0]["qw"] == 1.0,
           "~/fix: position, covariance block and the orientation-unknown convention")
        sx = math.sqrt(fix[0]["cov"][0])
        ok(0 < sx < 1e4, f"~/fix sigma_x = {sx:.3g} m is finite and positive")
    od = echo["odom"]
    if od and det:
        ok(od[0]["vx"] == det[0]["vx"] and od[0]["child"] == "receiver" and od[0]["tcov"][0] > 0
           and od[0]["tcov"][21] == -1.0, "~/odom: velocity from the 4-velocity, twist covariance, child frame")
    diags = echo["diagnostics"]
    ok(len(diags) > 0, f"received {len(diags)} /diagnostics arrays")
    if diags:
        last = {s["name"]: s for s in diags[-1]}
        ok(set(last) == {"pulsar_nav: fix", "pulsar_nav: sources", "pulsar_nav: input", "pulsar_nav: frame", "pulsar_nav: clock"},
           f"diagnostic tasks {sorted(last)}")
        fx = last.get("pulsar_nav: fix", {"values": {}})["values"]
        keys = {"gdop", "pdop", "sources_used", "residual_rms_m", "chi2", "clock_rate"}
        ok(keys <= set(fx), f"fix diagnostics keys {sorted(keys)}")
        src = last.get("pulsar_nav: sources", {"values": {}})["values"]
        ok(any(k.endswith(".rate_hz") for k in src) and "cycle_slips" in src and "stale" in src,
           "sources diagnostics: rate per source, slips, stale")
        inp = last.get("pulsar_nav: input", {"values": {}})["values"]
        if a.bad:
            ok(inp.get("unknown_source") == "1" and inp.get("bad_value") == "1",
               f"bad messages counted (unknown_source={inp.get('unknown_source')}, bad_value={inp.get('bad_value')})")
    if a.dropped:
        ok(len(after) > 0 and all(len(d["sources"]) == 5 for d in after)
           and all(a.dropped not in [s[0] for s in d["sources"]] for d in after),
           f"{len(after)} fixes after the change use the new 5-source frame without {a.dropped}")
        frames = [s for arr in diags for s in arr if s["name"] == "pulsar_nav: frame"]
        said = [s for s in frames if f"dropped [{a.dropped}]" in s["message"]]
        ok(bool(said), "diagnostics say the source was dropped" + (f": {said[-1]['message']!r}" if said else ""))
    if a.params:
        p = json.load(open(a.params))
        ok("solver.window_s" in p["list"] and "sources.names" in p["list"], f"list_parameters gave {len(p['list'])} names")
        ok(p["get"]["solver.degree"] == 2 and p["get"]["frame_id"] == "icrs", f"get_parameters {p['get']['solver.degree']}, {p['get']['frame_id']}")
        d = {x["name"]: x for x in p["describe"]}
        ok(d["solver.degree"]["int_range"] == [[0, 8]] and d["solver.degree"]["description"]
           and d["solver.window_s"]["float_range"], "describe_parameters has descriptions and ranges")
        s = p["set"]
        ok(s[0][0] is True, "a good value is accepted")
        ok(s[1][0] is False and "out of range" in s[1][1], f"a bad value is rejected with its reason: {s[1][1]!r}")
        ok(s[2][0] is False and "type" in s[2][1], f"a wrong type is rejected with its reason: {s[2][1]!r}")
        ok(p["after_set"] == [10.0, "rx-1"], f"values after the sets: {p['after_set']}")
        ok(p["too_few"][0] is False and "at least" in p["too_few"][1], f"a frame of too few sources is refused: {p['too_few'][1]!r}")
        ok(p["drop"][0] is True, "dropping a source is accepted")
        if a.events:
            ev = echo["events"]
            starts = [e for e in ev if e["new"]]
            ok(len(starts) == 1 and set(starts[0]["new"]) == set(p["list"]) and not ev[0]["changed"],
               f"one start-up /parameter_events declaring all {len(p['list'])} parameters "
               f"(got {[len(e['new']) for e in starts]})")
            changes = [e["changed"] for e in ev if not e["new"]]
            # PARAMETER_STRING = 4, PARAMETER_STRING_ARRAY = 9.
            want = [[["diagnostics.hardware_id", 4]], [["sources.exclude", 9]]]
            ok(changes == want,
               f"one event per accepted change, none for the three refused ones: {changes}")
    if a.tf:
        tf = [t for arr in echo["tf"] for t in arr]
        okfix = [d for d in det if d["status"] == 0]
        ok(len(echo["tf"]) == len(okfix) and all(len(arr) == 1 for arr in echo["tf"]),
           f"/tf: {len(echo['tf'])} messages of one transform for {len(okfix)} OK fixes")
        by_stamp = {tuple(f["stamp"]): f for f in fix}
        bad = [t for t in tf if (f := by_stamp.get(tuple(t["stamp"]))) is None
               or (t["x"], t["y"], t["z"], t["qw"], t["frame_id"]) != (f["x"], f["y"], f["z"], f["qw"], f["frame_id"])
               or t["child"] != "receiver"]
        ok(tf and not bad, f"every transform equals its fix ({want[0]} -> receiver, stamp, position): {len(bad)} differ")
    if fails:
        sys.exit(1)


def cmd_msgs(a):
    from rclpy.serialization import deserialize_message, serialize_message
    from pulsar_nav_msgs.msg import BeaconDef, DoubleDouble, SourceDef, SourceSet
    fails = []

    def ok(cond, what):
        print(f"{'PASS' if cond else 'FAIL'}: {what}", flush=True)
        if not cond:
            fails.append(what)

    consts = {
        "SourceDef.KIND_PULSAR": (SourceDef.KIND_PULSAR, 0), "SourceDef.KIND_BEACON": (SourceDef.KIND_BEACON, 1),
        "BeaconDef.WORLDLINE_KEPLER": (BeaconDef.WORLDLINE_KEPLER, 0),
        "BeaconDef.WORLDLINE_EARTH_SITE": (BeaconDef.WORLDLINE_EARTH_SITE, 1),
        "BeaconDef.WORLDLINE_INERTIAL": (BeaconDef.WORLDLINE_INERTIAL, 2),
        "BeaconDef.WORLDLINE_SPK": (BeaconDef.WORLDLINE_SPK, 3),
        "BeaconDef.DELAYS_NONE": (BeaconDef.DELAYS_NONE, 0), "BeaconDef.DELAYS_CISLUNAR": (BeaconDef.DELAYS_CISLUNAR, 1),
    }
    bad = {k: v for k, v in consts.items() if v[0] != v[1]}
    ok(not bad, f"rosidl constants of SourceDef and BeaconDef ({len(consts)}): {bad or 'as in the .msg'}")
    # rosidl checks a bounded sequence in the field setter when asked to
    # (check_fields=True; off by default since Jazzy).
    try:
        SourceDef(check_fields=True, beacon=[BeaconDef(), BeaconDef()])
        refused = False
    except (AssertionError, ValueError, TypeError):
        refused = True
    one = SourceDef(check_fields=True, beacon=[BeaconDef()])
    ok(refused and len(one.beacon) == 1, "SourceDef.beacon is bounded to one element (BeaconDef[<=1]; two refused by the setter)")
    lines = [json.loads(x) for x in open(f"{a.fixture}/lunar_source_set.jsonl")]
    ok(len(lines) == 1, f"{len(lines)} SourceSet in bags/lunar.mcap")
    ours = lines[0]
    raw = bytes.fromhex(ours["cdr"])
    m = deserialize_message(raw, SourceSet)

    def diff(exp, got, path):
        if isinstance(exp, dict):
            for k, v in exp.items():
                d = diff(v, getattr(got, k), f"{path}.{k}")
                if d:
                    return d
            return None
        if isinstance(exp, list):
            got = list(got)
            if len(got) != len(exp):
                return f"{path}: length {len(got)} != {len(exp)}"
            for i, (e, g) in enumerate(zip(exp, got)):
                d = diff(e, g, f"{path}[{i}]")
                if d:
                    return d
            return None
        if isinstance(exp, float):
            same = float(got) == exp and math.copysign(1, float(got)) == math.copysign(1, exp)
            return None if same else f"{path}: {got!r} != {exp!r}"
        return None if got == exp else f"{path}: {got!r} != {exp!r}"

    d = diff(ours["msg"], m, "SourceSet")
    kinds = [s.kind for s in m.sources]
    ok(d is None and kinds == [SourceDef.KIND_BEACON] * 4 and all(len(s.beacon) == 1 for s in m.sources),
       f"rclpy deserializes our lunar SourceSet to our values: {d or f'4 beacons, {[s.beacon[0].worldline for s in m.sources]} world-lines'}")
    b = m.sources[0].beacon[0]
    ok(b.worldline == BeaconDef.WORLDLINE_KEPLER and b.central_naif_id == 301 and b.e == 0.6
       and b.period_s == 1e-3 and b.delays == BeaconDef.DELAYS_CISLUNAR and isinstance(b.clock_offset_s, DoubleDouble),
       f"LUNA-1 is a Kepler beacon about NAIF 301 (e {b.e}, period {b.period_s} s, delays {b.delays})")
    # Byte for byte (Kilted), or, where Fast CDR leaves alignment padding
    # uninitialised (Jazzy), the same except in bytes that are padding
    # (zero) in ours, and decoding back to the same values.
    again = serialize_message(m)
    off = [i for i in range(min(len(raw), len(again))) if raw[i] != again[i]]
    back = diff(ours["msg"], deserialize_message(again, SourceSet), "SourceSet")
    ok(len(again) == len(raw) and all(raw[i] == 0 for i in off) and back is None,
       f"rclpy re-serializes it to our bytes ({len(again)} vs {len(raw)} bytes; "
       f"{'identical' if not off else f'{len(off)} padding bytes differ'}{'' if back is None else '; ' + back})")
    if fails:
        sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cmd", choices=["echo", "publish", "params", "check", "qos", "qos_check", "cli_echo_check", "msgs"])
    ap.add_argument("--fixture", required=True)
    ap.add_argument("--out")
    ap.add_argument("--echo")
    ap.add_argument("--params")
    ap.add_argument("--expect", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--settle", type=float, default=2.5)
    ap.add_argument("--ready", help="echo, qos: a file written once every subscription is matched")
    ap.add_argument("--rate", type=float, default=0.0)
    ap.add_argument("--after", type=int, default=8, help="params: fixes to wait for before the drop")
    ap.add_argument("--drop", default="J0437-4715")
    ap.add_argument("--dropped")
    ap.add_argument("--bad", action="store_true")
    ap.add_argument("--tf", action="store_true", help="echo: record /tf; check: one transform per OK fix")
    ap.add_argument("--events", action="store_true", help="echo: record /parameter_events; check: one per accepted change")
    ap.add_argument("--relative", action="store_true", help="check: the fixture's relative-origin solve")
    a = ap.parse_args()
    {"echo": cmd_echo, "publish": cmd_publish, "params": cmd_params, "check": cmd_check,
     "qos": cmd_qos, "qos_check": cmd_qos_check, "cli_echo_check": cmd_cli_echo_check, "msgs": cmd_msgs}[a.cmd](a)


if __name__ == "__main__":
    main()
