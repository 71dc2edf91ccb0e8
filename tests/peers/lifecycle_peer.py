"""An rclpy lifecycle client of the pulsar-nav node (started with
autostart:=false), run by scripts/peers/ros.sh inside a private network
namespace with only lo:

  lifecycle_peer.py --fixture DIR --out OUT.json [--rate R]

1. A failed configure: the frame's directions made degenerate (all six the
   same) with set_parameters_atomically while unconfigured; configure must
   answer success=false, get_state must stay unconfigured, the
   TransitionEvents must be configure then on_configure_failure, and
   /diagnostics must say why.
2. With the directions restored and the fixture's arrivals published at R
   times their pace all along: configure, activate, deactivate, activate,
   (cleanup while active: refused), deactivate, cleanup, shutdown.
   get_state is checked after each; the fixes received are counted in each
   phase: some while active, none while not (after 0.5 s for those in
   flight). Every TransitionEvent is checked against the design's edges.

Prints PASS/FAIL lines; exits 1 on any failure.
"""

import argparse
import json
import sys
import time

NODE = "/pulsar_nav"
MARGIN = 0.5  # s: fixes in flight when a deactivate returns


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fixture", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--rate", type=float, default=1.5)
    a = ap.parse_args()

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
    from lifecycle_msgs.msg import State, Transition, TransitionEvent
    from lifecycle_msgs.srv import ChangeState, GetState, GetAvailableStates, GetAvailableTransitions
    from rcl_interfaces.msg import Parameter, ParameterValue, ParameterType
    from rcl_interfaces.srv import GetParameters, SetParametersAtomically
    from diagnostic_msgs.msg import DiagnosticArray
    from pulsar_nav_msgs.msg import NavFix, PulseArrival

    fails = []

    def ok(cond, what):
        print(("PASS: " if cond else "FAIL: ") + what, flush=True)
        if not cond:
            fails.append(what)

    def qos(depth):
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)

    rclpy.init()
    node = rclpy.create_node("lifecycle_peer")
    fixes = []
    events = []
    diags = []
    node.create_subscription(NavFix, f"{NODE}/fix_detail", lambda m: fixes.append(time.time()), qos(1000))
    node.create_subscription(TransitionEvent, f"{NODE}/transition_event",
                             lambda m: events.append((m.transition.id, m.start_state.id, m.goal_state.id)), qos(10))

    def on_diag(m):
        for s in m.status:
            if s.name == "pulsar_nav: lifecycle":
                lvl = int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level)
                diags.append((lvl, s.message))
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos(100))
    pub = node.create_publisher(PulseArrival, "/pulse_arrivals", qos(100000))

    rows = [json.loads(l) for l in open(f"{a.fixture}/arrivals.jsonl")]
    t0 = rows[0]["sec"] + rows[0]["attos"] * 1e-18
    sched = {"start": None, "next": 0}

    def pump():
        """Publishes the arrivals that are due (once publishing started)."""
        if sched["start"] is None:
            return
        el = time.time() - sched["start"]
        while sched["next"] < len(rows):
            r = rows[sched["next"]]
            if (r["sec"] + r["attos"] * 1e-18 - t0) / a.rate > el:
                break
            m = PulseArrival()
            m.header.frame_id = "receiver"
            m.source_id = r["source_id"]
            m.clock.sec = r["sec"]
            m.clock.attos = r["attos"]
            m.has_pulse_number = r["has_pulse_number"]
            m.pulse_number = r["pulse_number"]
            m.sigma_s = r["sigma_s"]
            pub.publish(m)
            sched["next"] += 1

    def spin_for(s):
        end = time.time() + s
        while time.time() < end:
            pump()
            rclpy.spin_once(node, timeout_sec=0.002)

    clients = {}

    def call(srv, name, req):
        c = clients.get(name)
        if c is None:
            c = clients[name] = node.create_client(srv, f"{NODE}/{name}")
            end = time.time() + 20
            while not c.service_is_ready() and time.time() < end:
                spin_for(0.05)
            if not c.service_is_ready():
                raise SystemExit(f"FAIL: service {NODE}/{name} not available")
        fut = c.call_async(req)
        end = time.time() + 10
        while not fut.done() and time.time() < end:
            pump()
            rclpy.spin_once(node, timeout_sec=0.002)
        if fut.result() is None:
            raise SystemExit(f"FAIL: {name} got no response")
        return fut.result()

    def state():
        return call(GetState, "get_state", GetState.Request()).current_state

    def change(tid, label=""):
        return call(ChangeState, "change_state",
                    ChangeState.Request(transition=Transition(id=tid, label=label))).success

    def set_dirs(v):
        p = Parameter(name="sources.direction_icrs",
                      value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=v))
        return call(SetParametersAtomically, "set_parameters_atomically",
                    SetParametersAtomically.Request(parameters=[p])).result

    out = {}
    s = state()
    ok(s.id == State.PRIMARY_STATE_UNCONFIGURED and s.label == "unconfigured",
       f"get_state at start: {s.id} {s.label!r} (autostart:=false)")
    st = call(GetAvailableStates, "get_available_states", GetAvailableStates.Request())
    ids = [x.id for x in st.available_states]
    ok(sorted(ids) == [1, 2, 3, 4, 10, 11, 12, 13, 14, 15], f"get_available_states: {ids}")
    tr = call(GetAvailableTransitions, "get_available_transitions", GetAvailableTransitions.Request())
    avail = sorted((x.transition.id, x.transition.label) for x in tr.available_transitions)
    ok(avail == [(1, "configure"), (5, "shutdown")], f"get_available_transitions when unconfigured: {avail}")

    # ---- 1. a failed configure
    good = list(call(GetParameters, "get_parameters",
                     GetParameters.Request(names=["sources.direction_icrs"])).values[0].double_array_value)
    ok(len(good) == 18, f"sources.direction_icrs has {len(good)} numbers (6 sources)")
    r = set_dirs((good[:3] * 6))
    ok(r.successful, f"degenerate directions accepted while unconfigured (configure validates): {r.reason!r}")
    events.clear()
    diags.clear()
    success = change(Transition.TRANSITION_CONFIGURE)
    s = state()
    ok(success is False and s.id == State.PRIMARY_STATE_UNCONFIGURED,
       f"configure with a degenerate frame: success={success}, get_state {s.id} {s.label!r}")
    end = time.time() + 5
    while time.time() < end and (len(events) < 2 or not any(l == 2 for l, _ in diags)):
        spin_for(0.05)
    ok(events[:2] == [(1, 1, 10), (11, 10, 1)],
       f"TransitionEvents configure, on_configure_failure: {events[:2]}")
    why = [m for l, m in diags if l == 2]
    ok(bool(why) and "singular" in why[-1], "/diagnostics says why at ERROR: " + (repr(why[-1]) if why else "nothing"))
    r = set_dirs(good)
    ok(r.successful, "the frame's directions restored")
    events.clear()

    # ---- 2. the lifecycle with arrivals flowing
    phases = []  # (name, active, t_start, t_end)
    sched["start"] = time.time()

    def phase(name, active, seconds):
        t = time.time()
        spin_for(seconds)
        phases.append((name, active, t, time.time()))

    def step(tid, want, label=""):
        success = change(tid, label)
        s = state()
        ok(success is True and s.id == want,
           f"change_state {tid} {label!r}: success={success}, get_state {s.id} {s.label!r}")

    phase("unconfigured", False, 2.0)
    step(Transition.TRANSITION_CONFIGURE, State.PRIMARY_STATE_INACTIVE)
    phase("inactive", False, 2.0)
    step(Transition.TRANSITION_ACTIVATE, State.PRIMARY_STATE_ACTIVE)
    phase("active", True, 12.0)
    step(Transition.TRANSITION_DEACTIVATE, State.PRIMARY_STATE_INACTIVE)
    phase("inactive again", False, 3.0)
    step(0, State.PRIMARY_STATE_ACTIVE, "activate")
    tr = call(GetAvailableTransitions, "get_available_transitions", GetAvailableTransitions.Request())
    avail = sorted((x.transition.id, x.transition.label) for x in tr.available_transitions)
    ok(avail == [(4, "deactivate"), (7, "shutdown")], f"get_available_transitions when active: {avail}")
    phase("active again", True, 7.0)
    success = change(Transition.TRANSITION_CLEANUP)
    s = state()
    ok(success is False and s.id == State.PRIMARY_STATE_ACTIVE,
       f"cleanup while active is refused: success={success}, get_state {s.id} {s.label!r}")
    step(Transition.TRANSITION_DEACTIVATE, State.PRIMARY_STATE_INACTIVE)
    phase("inactive before cleanup", False, 2.0)
    step(Transition.TRANSITION_CLEANUP, State.PRIMARY_STATE_UNCONFIGURED)
    phase("cleaned up", False, 2.0)
    step(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN, State.PRIMARY_STATE_FINALIZED)
    phase("finalized", False, 2.0)
    published = sched["next"]

    counts = []
    for name, active, t1, t2 in phases:
        if active:
            n = sum(1 for t in fixes if t1 <= t <= t2 + MARGIN)
        else:
            n = sum(1 for t in fixes if t1 + MARGIN <= t <= t2)
        counts.append((name, active, n))
        if active:
            ok(n >= 3, f"{name}: {n} fixes received in {t2 - t1:.1f} s")
        else:
            ok(n == 0, f"{name}: {n} fixes received in {t2 - t1:.1f} s (none while not active)")
    ok(len(fixes) == sum(n for _, _, n in counts),
       f"every fix ({len(fixes)}) fell in an active phase (or its {MARGIN} s tail)")
    want = [(1, 1, 10), (10, 10, 2), (3, 2, 13), (30, 13, 3), (4, 3, 14), (40, 14, 2),
            (3, 2, 13), (30, 13, 3), (4, 3, 14), (40, 14, 2), (2, 2, 11), (20, 11, 1),
            (5, 1, 12), (50, 12, 4)]
    ok(events == want, f"{len(events)} TransitionEvents (transition, start, goal) as the design: {events}")
    out = {"phases": counts, "events": events, "published": published, "fixes": len(fixes)}
    with open(a.out, "w") as f:
        json.dump(out, f)
    print(f"lifecycle: published {published} arrivals; fixes per phase {counts}", flush=True)
    node.destroy_node()
    rclpy.shutdown()
    if fails:
        sys.exit(1)


if __name__ == "__main__":
    main()
