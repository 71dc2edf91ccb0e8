"""A Cyclone DDS (Python, cyclonedds 11) publisher of pulsar_nav_msgs/PulseArrival,
with the type written as IDL dataclasses and ROS 2 naming (topic rt/...,
type pkg::msg::dds_::Type_). Run by scripts/peers/ros.sh inside a private
network namespace with a loopback-only CYCLONEDDS_URI.

  cyclone_pub.py --fixture DIR [--domain N]
"""

import argparse
import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, int64, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class ClockReading(IdlStruct, typename="pulsar_nav_msgs::msg::dds_::ClockReading_"):
    sec: int64
    attos: uint64


@dataclass
class PulseArrival(IdlStruct, typename="pulsar_nav_msgs::msg::dds_::PulseArrival_"):
    header: Header
    source_id: str
    clock: ClockReading
    has_pulse_number: bool
    pulse_number: int64
    sigma_s: float64


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fixture", required=True)
    ap.add_argument("--domain", type=int, default=0)
    a = ap.parse_args()
    rows = [json.loads(l) for l in open(f"{a.fixture}/arrivals.jsonl")]
    qos = Qos(
        Policy.Reliability.Reliable(duration(seconds=5)),
        Policy.History.KeepAll,
        Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )
    dp = DomainParticipant(a.domain)
    topic = Topic(dp, "rt/pulse_arrivals", PulseArrival, qos=qos)
    w = DataWriter(dp, topic, qos=qos)
    end = time.time() + 20
    while not w.get_matched_subscriptions() and time.time() < end:
        time.sleep(0.05)
    if not w.get_matched_subscriptions():
        print("FAIL: Cyclone DDS writer never matched the node's subscription", flush=True)
        sys.exit(1)
    time.sleep(0.5)
    for r in rows:
        w.write(PulseArrival(
            header=Header(stamp=Time(sec=0, nanosec=0), frame_id="receiver"),
            source_id=r["source_id"],
            clock=ClockReading(sec=r["sec"], attos=r["attos"]),
            has_pulse_number=r["has_pulse_number"],
            pulse_number=r["pulse_number"],
            sigma_s=r["sigma_s"],
        ))
    # Reliable KeepAll: stay until the node has acknowledged every sample
    # (a fixed pause could drop the tail when the node is slow to take it).
    try:
        w.wait_for_acks(duration(seconds=60))
    except Exception as e:  # an older binding without wait_for_acks
        print(f"note: wait_for_acks unavailable ({e}); pausing 2 s", flush=True)
        time.sleep(2.0)
    print(f"PASS: Cyclone DDS published {len(rows)} PulseArrival messages", flush=True)


if __name__ == "__main__":
    main()
