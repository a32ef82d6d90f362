#!/usr/bin/env python3
"""Reads a vessel's shore link with Zenoh's own Python client (eclipse-zenoh), as a
shore tool in another language would: decodes the vessel states from their documented
fixed layout (docs/shore.md), sends one order and reads the link's answer.

    python3 tools/check_zenoh.py tcp/127.0.0.1:7447 --namespace vessel \
        --credentials shore.txt --samples 20 --order hold

Prints one JSON line; exits 1 if no state, a state that does not decode, or no answer.
"""

import argparse
import json
import math
import struct
import sys
import time

import zenoh

# VesselState, layout v7: Header (sequence u64, mission_time_s f64), then x, y, psi, u,
# v, r, shaft_speed, rudder_angle, position_sigma, heading_sigma, speed_sigma (f64),
# flags u32, _reserved u32; little-endian, 112 bytes.
STATE = struct.Struct("<Qd11dII")
STATE_ENCODING = "application/x-vessel-sample;vessel.VesselState.v7"


def config(endpoint, credentials):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if credentials:
        with open(credentials) as f:
            line = next(l.strip() for l in f if l.strip() and not l.startswith("#"))
        user, password = line.split(":", 1)
        conf.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        conf.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    return conf


def read_states(session, namespace, wanted, timeout_s):
    sub = session.declare_subscriber(f"vessel/{namespace}/vessel_state")
    states, deadline = [], time.time() + timeout_s
    while len(states) < wanted and time.time() < deadline:
        sample = sub.try_recv()
        if sample is None:
            time.sleep(0.01)
            continue
        encoding = str(sample.encoding)
        payload = sample.payload.to_bytes()
        if encoding != STATE_ENCODING or len(payload) != STATE.size:
            raise SystemExit(f"unexpected sample: encoding {encoding}, {len(payload)} bytes")
        fields = STATE.unpack(payload)
        link_seq = int.from_bytes(sample.attachment.to_bytes(), "little")
        states.append({"sequence": fields[0], "t": fields[1], "x": fields[2],
                       "y": fields[3], "psi": fields[4], "u": fields[5],
                       "flags": fields[13], "link_sequence": link_seq})
    sub.undeclare()
    return states


def send_order(session, namespace, order, timeout_s):
    acks = session.declare_subscriber(f"vessel/{namespace}/command_ack")
    time.sleep(0.3)  # the subscription reaches the link before the order does
    session.put(f"vessel/{namespace}/command", order)
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        sample = acks.try_recv()
        if sample is not None:
            return sample.payload.to_string()
        time.sleep(0.01)
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("endpoint")
    ap.add_argument("--namespace", default="vessel")
    ap.add_argument("--credentials")
    ap.add_argument("--samples", type=int, default=10)
    ap.add_argument("--order")
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()
    session = zenoh.open(config(args.endpoint, args.credentials))
    states = read_states(session, args.namespace, args.samples, args.timeout)
    report = {"states": len(states)}
    if states:
        times = [s["t"] for s in states]
        report.update({
            "first": states[0], "last": states[-1],
            "finite": all(math.isfinite(v) for s in states for v in (s["x"], s["y"], s["psi"], s["u"])),
            "time_increases": all(b > a for a, b in zip(times, times[1:])),
            "link_sequence_consecutive": all(
                b["link_sequence"] == a["link_sequence"] + 1 for a, b in zip(states, states[1:])),
        })
    if args.order:
        report["answer"] = send_order(session, args.namespace, args.order, args.timeout)
    session.close()
    print(json.dumps(report))
    ok = (len(states) == args.samples and report["finite"] and report["time_increases"]
          and report["link_sequence_consecutive"]
          and (not args.order or report["answer"] is not None))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
