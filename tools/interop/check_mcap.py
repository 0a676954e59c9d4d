#!/usr/bin/env python3
"""Reads a run folder's run.mcap with PyPI's `mcap` and `mcap-protobuf-support` packages (an
implementation independent of the Rust writer) and checks it against the run's summary.json:
channels and their schemas, one message per control tick on the per-tick channels, times
increasing, and values (lowest true base height, largest drift, contacts, refusals, sit-down,
stale ticks) equal to the summary's. Prints one JSON line of what it found; exits non-zero on
the first mismatch.

    python3 tools/interop/check_mcap.py RUN_DIR
"""
import json
import math
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

PER_TICK = {
    "/locoman/controller": "Controller",
    "/locoman/joints": "Joints",
    "/locoman/sensors": "Sensors",
    "/locoman/base": "BaseStates",
}
OTHER = {
    "/tf": "foxglove.FrameTransforms",
    "/robot": "foxglove.SceneUpdate",
    "/scene": "foxglove.SceneUpdate",
    "/log": "foxglove.Log",
}


def fail(msg):
    print(f"check_mcap: {msg}", file=sys.stderr)
    sys.exit(1)


def main(run_dir):
    summary = json.load(open(f"{run_dir}/summary.json"))
    # The summary covers the run's first control_steps ticks (`locoman real` logs the e-stop's
    # damped ticks after them too).
    n = summary["control_steps"]
    counts = {}
    last_ns = {}
    ticks = []
    min_z = math.inf
    p0 = None
    max_drift = 0.0
    body_contact = torso_contact = other_body_contact = False
    refused = sat_down = stale = 0
    requests = []
    has_truth = False
    joints = None
    tf_frames = set()
    scene_frames = set()
    with open(f"{run_dir}/run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        if header.profile != "locoman":
            fail(f"profile {header.profile!r}")
        summ = reader.get_summary()
        for ch in summ.channels.values():
            sch = summ.schemas[ch.schema_id]
            want = PER_TICK.get(ch.topic) or OTHER.get(ch.topic)
            if want is None:
                fail(f"unexpected channel {ch.topic}")
            if ch.message_encoding != "protobuf" or sch.encoding != "protobuf":
                fail(f"{ch.topic}: encoding {ch.message_encoding}/{sch.encoding}")
            if not sch.name.endswith(want):
                fail(f"{ch.topic}: schema {sch.name}, expected {want}")
        topics = {ch.topic for ch in summ.channels.values()}
        missing = set(PER_TICK) | {"/tf", "/robot"} - topics
        if missing - topics:
            fail(f"missing channels {sorted(missing - topics)}")
        for schema, channel, message, m in reader.iter_decoded_messages(log_time_order=False):
            t = channel.topic
            counts[t] = counts.get(t, 0) + 1
            if message.log_time < last_ns.get(t, 0):
                fail(f"{t}: log time goes back at message {counts[t]}")
            last_ns[t] = message.log_time
            if t == "/locoman/controller":
                ticks.append(m.tick)
                if counts[t] > n:
                    continue
                if m.request:
                    requests.append(m.request + (f" (refused: {m.request_refusal})" if m.request_refusal else ""))
                refused += m.refusal != ""
                sat_down += m.source == "sit_down"
                stale += m.source == "stale"
            elif counts[t] > n:
                continue
            elif t == "/locoman/base" and m.truth.valid:
                p = m.truth.position
                if p0 is None:
                    p0 = list(p)
                min_z = min(min_z, p[2])
                max_drift = max(max_drift, math.dist(p, p0))
            elif t == "/locoman/sensors":
                has_truth |= m.has_truth
                body_contact |= m.body_contact
                torso_contact |= m.torso_contact
                other_body_contact |= m.other_body_contact
            elif t == "/locoman/joints" and joints is None:
                joints = list(m.name)
                if not (len(m.position) == len(m.position_command) == len(m.kp) == len(joints)):
                    fail("joint arrays of different lengths")
            elif t == "/tf":
                tf_frames |= {x.child_frame_id for x in m.transforms}
            elif t == "/robot":
                scene_frames |= {e.frame_id for e in m.entities}
    for t in PER_TICK:
        if counts.get(t, 0) < n:
            fail(f"{t}: {counts.get(t, 0)} messages for {n} control ticks")
    if ticks[:n] != list(range(ticks[0], ticks[0] + n)):
        fail("controller ticks are not consecutive")
    for t in ("/tf", "/robot"):
        if counts.get(t, 0) == 0:
            fail(f"{t}: no message")
    # Every shape of the robot hangs on a frame that /tf places, and the estimate has its own.
    if not scene_frames or not scene_frames <= tf_frames or "estimate" not in tf_frames:
        fail(f"/robot frames {sorted(scene_frames - tf_frames)} not in /tf ({sorted(tf_frames)})")
    if has_truth and "min_base_height_m" in summary:
        # The log rounds positions to 2^-14 m and starts a tick after the summary's start.
        if abs(min_z - summary["min_base_height_m"]) > 2e-4:
            fail(f"lowest base {min_z} against the summary's {summary['min_base_height_m']}")
        if abs(max_drift - summary["max_base_drift_m"]) > 5e-3:
            fail(f"largest drift {max_drift} against the summary's {summary['max_base_drift_m']}")
    if has_truth and (body_contact, torso_contact) != (summary["body_contact"], summary["torso_contact"]):
        fail(f"contacts {body_contact}, {torso_contact} against the summary's")
    if has_truth and other_body_contact != summary["other_body_contact"]:
        fail(f"other body contact {other_body_contact} against the summary's")
    for name, got in (("refused_ticks", refused), ("sat_down_ticks", sat_down), ("stale_ticks", stale)):
        if got != summary[name]:
            fail(f"{name}: {got} in the log, {summary[name]} in the summary")
    print(json.dumps({
        "run": run_dir, "messages": counts, "control_steps": n, "joints": len(joints or []),
        "min_base_height_m": min_z if has_truth else None, "max_base_drift_m": max_drift if has_truth else None,
        "refused_ticks": refused, "requests": requests, "tf_frames": len(tf_frames), "shape_frames": len(scene_frames),
    }))


if __name__ == "__main__":
    main(sys.argv[1])
