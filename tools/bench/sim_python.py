#!/usr/bin/env python3
"""Time a plain `mujoco` Python loop on the model `locoman bench sim --export DIR` wrote.

    target/release/locoman bench sim --export /tmp/simbench --save /tmp/ours.json
    python3 tools/bench/sim_python.py /tmp/simbench > /tmp/python.json
    target/release/locoman bench sim --from /tmp/ours.json --baseline /tmp/python.json

Same loop as ours: reset to the standing state every `reset_every` steps, constant controls,
each `mj_step` timed alone (perf_counter_ns, its median overhead subtracted). Prints the JSON
report `locoman bench` reads. Needs `pip install mujoco==3.17.0` (cargo xtask bench installs it
from the wheel it already downloaded).
"""

import json
import sys
import time
from pathlib import Path

import mujoco


def main():
    folder = Path(sys.argv[1])
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    setup = json.loads((folder / "initial.json").read_text())
    model = mujoco.MjModel.from_xml_path(str(folder / "scene.mjcf"))
    data = mujoco.MjData(model)
    clock = time.perf_counter_ns
    marks = []
    for _ in range(20000):
        a = clock()
        marks.append(clock() - a)
    marks.sort()
    overhead = marks[len(marks) // 2]
    best = None
    for _ in range(rounds):
        samples = []
        for k in range(setup["steps"]):
            if k % setup["reset_every"] == 0:
                mujoco.mj_resetData(model, data)
                data.qpos[:] = setup["qpos"]
                data.ctrl[:] = setup["ctrl"]
            a = clock()
            mujoco.mj_step(model, data)
            samples.append(max(0, clock() - a - overhead))
        samples.sort()
        row = {
            "name": "mj_step",
            "median_ns": float(samples[len(samples) // 2]),
            "p99_ns": float(samples[round((len(samples) - 1) * 0.99)]),
        }
        if best is None or row["median_ns"] < best["median_ns"]:
            best = row
    print(json.dumps({
        "implementation": f"mujoco {mujoco.__version__} (Python)",
        "robot": "locoman",
        "nv": int(model.nv),
        "samples": setup["steps"],
        "rounds": rounds,
        "timer_overhead_ns": float(overhead),
        "results": [best],
    }, indent=2))


if __name__ == "__main__":
    main()
