#!/usr/bin/env python3
"""Regenerate the Pinocchio reference data that the Rust tests of locoman-dynamics compare to.

Usage (from the repository root; needs `pip install pin numpy`):
    python3 tools/oracle/pinocchio_reference.py [--states 100] [--seed 7]

For each model below it writes
    tests/data/pinocchio/<name>.json    header: layout, frame names, Pinocchio version
    tests/data/pinocchio/<name>.f64.gz  gzip of little-endian f64 records, one per state

Configuration layout is locoman-rs's: like Pinocchio's except that a continuous joint takes one
angle (Pinocchio: cos, sin). Each record holds, in order:
    q (nq), v (nv), a (nv), tau_in (nv),
    M (nv*nv, row-major), h (nv), g (nv), tau = rnea(q, v, a) (nv), ddq = aba(q, v, tau_in) (nv),
    com (3), mass (1),
    per body frame in header order: position (3), rotation (9, row-major),
        velocity LOCAL (6), WORLD (6), LOCAL_WORLD_ALIGNED (6)   [forwardKinematics(q, v, a)],
        jacobian LOCAL_WORLD_ALIGNED (6*nv, row-major),
        J̇q̇ classical, LOCAL_WORLD_ALIGNED (6) and LOCAL (6)   [forwardKinematics(q, v, 0)],
    per key frame in header order: jacobian LOCAL (6*nv) and WORLD (6*nv).
Spatial 6-vectors are [linear; angular].
"""

import argparse
import gzip
import json
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[2]
MODELS = [
    # name, urdf, floating base, key frames (extra Jacobians)
    ("locoman", "assets/urdf/locoman.urdf", True, ["trunk", "1_FR_foot", "3_RR_foot", "1_FR_eef", "2_FL_eef"]),
    ("go1", "assets/urdf/go1.urdf", True, ["trunk", "2_FL_foot", "4_RL_foot"]),
    ("rail_arm_fixed", "tests/data/urdf/rail_arm.urdf", False, ["tool_tip", "finger_right", "camera_head"]),
    ("rail_arm_floating", "tests/data/urdf/rail_arm.urdf", True, ["tool_tip", "finger_left"]),
]
RF = pin.ReferenceFrame


def random_state(model, rng):
    """Random (q_ours, q_pin, v, a, tau) with joints inside their limits."""
    q_ours, q_pin = [], []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        sl = slice(jm.idx_q, jm.idx_q + jm.nq)
        short = jm.shortname()
        if short == "JointModelFreeFlyer":
            pos = rng.uniform(-1.0, 1.0, 3)
            quat = rng.normal(size=4)
            quat /= np.linalg.norm(quat)
            vals = list(pos) + list(quat)
            q_ours += vals
            q_pin += vals
        elif jm.nq == 2:  # continuous: (cos, sin) in Pinocchio
            th = rng.uniform(-np.pi, np.pi)
            q_ours.append(th)
            q_pin += [np.cos(th), np.sin(th)]
        else:
            lo, hi = model.lowerPositionLimit[sl][0], model.upperPositionLimit[sl][0]
            if not (np.isfinite(lo) and np.isfinite(hi)):
                lo, hi = -np.pi, np.pi
            th = rng.uniform(lo, hi)
            q_ours.append(th)
            q_pin.append(th)
    v = rng.uniform(-2.0, 2.0, model.nv)
    a = rng.uniform(-5.0, 5.0, model.nv)
    tau = rng.uniform(-1.0, 1.0, model.nv)
    return np.array(q_ours), np.array(q_pin), v, a, tau


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--states", type=int, default=100)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    out_dir = ROOT / "tests" / "data" / "pinocchio"
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, urdf, floating, key_frames in MODELS:
        path = str(ROOT / urdf)
        model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer()) if floating else pin.buildModelFromUrdf(path)
        data = model.createData()
        body_frames = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        fid = {n: model.getFrameId(n, pin.FrameType.BODY) for n in body_frames}
        nq_ours = sum(1 if model.joints[j].nq == 2 else model.joints[j].nq for j in range(1, model.njoints))
        records = []
        for _ in range(args.states):
            q, qp, v, a, tau_in = random_state(model, rng)
            rec = [q, v, a, tau_in]
            M = pin.crba(model, data, qp)
            M = np.triu(M) + np.triu(M, 1).T
            rec.append(M.reshape(-1))
            rec.append(pin.nonLinearEffects(model, data, qp, v))
            rec.append(pin.computeGeneralizedGravity(model, data, qp))
            rec.append(pin.rnea(model, data, qp, v, a))
            rec.append(pin.aba(model, data, qp, v, tau_in))
            rec.append(pin.centerOfMass(model, data, qp))
            rec.append([pin.computeTotalMass(model)])
            # Placements and velocities with (q, v, a); drift with (q, v, 0).
            pin.forwardKinematics(model, data, qp, v, a)
            pin.updateFramePlacements(model, data)
            per_frame = {}
            for n in body_frames:
                f = fid[n]
                M_f = data.oMf[f]
                per_frame[n] = [
                    M_f.translation,
                    M_f.rotation.reshape(-1),
                    pin.getFrameVelocity(model, data, f, RF.LOCAL).vector,
                    pin.getFrameVelocity(model, data, f, RF.WORLD).vector,
                    pin.getFrameVelocity(model, data, f, RF.LOCAL_WORLD_ALIGNED).vector,
                ]
            pin.computeJointJacobians(model, data, qp)
            pin.updateFramePlacements(model, data)
            for n in body_frames:
                per_frame[n].append(pin.getFrameJacobian(model, data, fid[n], RF.LOCAL_WORLD_ALIGNED).reshape(-1))
            pin.forwardKinematics(model, data, qp, v, np.zeros(model.nv))
            pin.updateFramePlacements(model, data)
            for n in body_frames:
                per_frame[n].append(pin.getFrameClassicalAcceleration(model, data, fid[n], RF.LOCAL_WORLD_ALIGNED).vector)
                per_frame[n].append(pin.getFrameClassicalAcceleration(model, data, fid[n], RF.LOCAL).vector)
            for n in body_frames:
                rec += per_frame[n]
            pin.computeJointJacobians(model, data, qp)
            pin.updateFramePlacements(model, data)
            for n in key_frames:
                rec.append(pin.getFrameJacobian(model, data, fid[n], RF.LOCAL).reshape(-1))
                rec.append(pin.getFrameJacobian(model, data, fid[n], RF.WORLD).reshape(-1))
            records.append(np.concatenate([np.asarray(x, dtype=np.float64).reshape(-1) for x in rec]))
        blob = np.stack(records).astype("<f8")
        header = {
            "generator": "tools/oracle/pinocchio_reference.py",
            "pinocchio_version": pin.__version__,
            "seed": args.seed,
            "urdf": urdf,
            "floating_base": floating,
            "nq": nq_ours,
            "nv": model.nv,
            "states": args.states,
            "record_len": int(blob.shape[1]),
            "joint_names": [model.names[j] for j in range(1, model.njoints)],
            "body_frames": body_frames,
            "key_frames": key_frames,
        }
        (out_dir / f"{name}.json").write_text(json.dumps(header, indent=1) + "\n")
        with gzip.GzipFile(out_dir / f"{name}.f64.gz", "wb", mtime=0) as fh:
            fh.write(blob.tobytes())
        print(f"{name}: {args.states} states, {blob.shape[1]} numbers each")


if __name__ == "__main__":
    main()
