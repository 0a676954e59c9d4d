#!/usr/bin/env python3
"""Check `locoman dynamics` against Pinocchio on any URDF (the issue's acceptance check).

    python3 tools/oracle/check_dynamics_cli.py ROBOT.urdf [--fixed] [--random 100] [--tol 1e-9]

Runs `locoman dynamics --urdf ROBOT.urdf --random N`, feeds the q, v, a it used to Pinocchio
(continuous joints: one angle in locoman-rs, (cos, sin) in Pinocchio) and compares M, h, g, tau,
ddq, com, mass and, for every frame (matched by name and kind), placement, LOCAL_WORLD_ALIGNED
Jacobian and classical drift J̇q̇. Exits non-zero on the first disagreement above --tol.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[2]
KIND = {"body": pin.FrameType.BODY, "joint": pin.FrameType.JOINT, "fixed_joint": pin.FrameType.FIXED_JOINT}
RF = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def to_pin_q(model, q):
    out = []
    k = 0
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq == 2 and jm.nv == 1:
            out += [np.cos(q[k]), np.sin(q[k])]
            k += 1
        else:
            out += list(q[k:k + jm.nq])
            k += jm.nq
    return np.array(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("urdf")
    ap.add_argument("--fixed", action="store_true")
    ap.add_argument("--random", type=int, default=100)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--exe", default=str(ROOT / "target" / "release" / "locoman"))
    args = ap.parse_args()
    cmd = [args.exe, "dynamics", "--urdf", args.urdf, "--random", str(args.random), "--seed", str(args.seed)]
    if args.fixed:
        cmd += ["--base", "fixed"]
    lines = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()
    model = pin.buildModelFromUrdf(args.urdf) if args.fixed else pin.buildModelFromUrdf(args.urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    worst = 0.0

    def close(what, ours, theirs):
        nonlocal worst
        ours, theirs = np.asarray(ours, dtype=float), np.asarray(theirs, dtype=float)
        if ours.shape != theirs.shape:
            sys.exit(f"{what}: shape {ours.shape} vs Pinocchio {theirs.shape}")
        err = float(np.max(np.abs(ours - theirs))) if ours.size else 0.0
        worst = max(worst, err)
        if err > args.tol:
            sys.exit(f"{what}: max difference {err:.3e} > {args.tol}")

    frames_checked = 0
    for s, line in enumerate(lines):
        st = json.loads(line)
        q = to_pin_q(model, st["q"])
        v, a = np.array(st["v"]), np.array(st["a"])
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        close(f"state {s} M", st["M"], M)
        close(f"state {s} h", st["h"], pin.nonLinearEffects(model, data, q, v))
        close(f"state {s} g", st["g"], pin.computeGeneralizedGravity(model, data, q))
        tau = pin.rnea(model, data, q, v, a)
        close(f"state {s} tau", st["tau"], tau)
        if st["ddq"] is None:
            # Singular mass matrix: we refuse (a warning in the output); Pinocchio gives NaN or garbage.
            print(f"state {s}: {st.get('warning')}")
        else:
            close(f"state {s} ddq", st["ddq"], pin.aba(model, data, q, v, np.array(st["tau"])))
        close(f"state {s} com", st["com"], pin.centerOfMass(model, data, q))
        close(f"state {s} mass", [st["mass"]], [pin.computeTotalMass(model)])
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = {}
        for f in st["frames"]:
            if not model.existFrame(f["name"], KIND[f["kind"]]):
                continue
            fid = model.getFrameId(f["name"], KIND[f["kind"]])
            close(f"state {s} frame {f['name']} position", f["position"], data.oMf[fid].translation)
            close(f"state {s} frame {f['name']} rotation", f["rotation"], data.oMf[fid].rotation)
            jac[fid] = pin.getFrameJacobian(model, data, fid, RF)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        for f in st["frames"]:
            if not model.existFrame(f["name"], KIND[f["kind"]]):
                continue
            fid = model.getFrameId(f["name"], KIND[f["kind"]])
            close(f"state {s} frame {f['name']} jacobian", f["jacobian"], jac[fid])
            close(f"state {s} frame {f['name']} jdot_qdot", f["jdot_qdot"],
                  pin.getFrameClassicalAcceleration(model, data, fid, RF).vector)
            frames_checked += 1
    print(f"{args.urdf}: {len(lines)} states, {frames_checked} frame checks, max difference {worst:.2e} (tol {args.tol})")


if __name__ == "__main__":
    main()
