"""Two trees side by side, interleaved (ABBA...): swarmnav bench --json, ros_bench, and 20 in-process missions.

    python docs/scripts/ab_bench.py BEFORE_TREE AFTER_TREE [ROUNDS] [bench,ros,missions] > table.md

Each measurement runs in a fresh process with PYTHONPATH=<tree>; the raw figures go to ab.json beside the
table. How a change is checked: docs/RESULTS.md, "Does launch --lockstep reproduce run, and does a change
keep behaviour?". The missions pin the paper's surface (rbf_smoothing 0), so that trees of either default time
the same missions.
"""
import json, os, subprocess, sys
PY = sys.executable
TREES = {"before": sys.argv[1], "after": sys.argv[2]}
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 2
what = sys.argv[4].split(",") if len(sys.argv) > 4 else ["bench", "ros", "missions"]
out = {k: {"bench": [], "ros": [], "missions": []} for k in TREES}

def run(tree, args):
    env = {**os.environ, "PYTHONPATH": tree}
    p = subprocess.run([PY, *args], cwd=tree, env=env, capture_output=True, text=True, timeout=1800)
    if p.returncode != 0:
        raise SystemExit(f"{tree} {args}: {p.stderr[-2000:]}")
    return p.stdout

import statistics as st

def table(d):
    def rows(d, name):
        out = {}
        for b in d[name]["bench"]:
            for g in b["gossip"]:
                out.setdefault(f"gossip N={g['n']} epoch ms", []).append(1000 * g["epoch_s"])
                out.setdefault(f"gossip N={g['n']} ratio to floor", []).append(g["ratio_to_floor"])
            out.setdefault("planning median ms/leg", []).append(1000 * b["planning"]["median_plan_s"])
            for k, v in b["ml_waypoint"]["kernels"].items():
                out.setdefault(f"ML waypoint {k} median s", []).append(v["median_s"])
            r = b["ros"]
            out.setdefault("bench ros epoch ms (auth on)", []).append(r["mission_epoch_ms_auth_on"])
            out.setdefault("bench ros ratio to String floor", []).append(r["ratio_auth_on_to_string"])
        for r in d[name]["ros"]:
            for k in ("mission_epoch_ms_auth_on", "mission_cycle_ms_auth_on", "mission_epoch_ms_auth_off",
                      "floor_string_epoch_ms", "floor_serialized_epoch_ms", "ratio_auth_on_to_string", "ratio_auth_on_to_serialized"):
                if r.get(k) is not None:
                    out.setdefault(f"ros_bench {k}", []).append(r[k])
        for w in d[name]["missions"]:
            out.setdefault("run: median wall s of 20 missions", []).append(st.median(w))
            out.setdefault("run: total wall s of 20 missions", []).append(sum(w))
        return out

    b, a = rows(d, "before"), rows(d, "after")
    print("| measure | before (per round) | after (per round) | after / before (medians) |")
    print("|---|---|---|---|")
    for k in b:
        fb = ", ".join(f"{x:.4g}" for x in b[k]); fa = ", ".join(f"{x:.4g}" for x in a.get(k, []))
        r = st.median(a[k]) / st.median(b[k]) if k in a and st.median(b[k]) else float("nan")
        print(f"| {k} | {fb} | {fa} | {r:.3f} |")


MISSIONS = ("import json,sys,time; from world_sim.mission.runner import run_mission; "
            "from world_sim.sim.scenario import Scenario; "
            "w=[run_mission(Scenario(seed=s, rbf_smoothing=0.0))['wall_s'] for s in range(20)]; print(json.dumps(w))")
MISSIONS_OLD = MISSIONS.replace("world_sim.mission.runner", "world_sim.mission").replace("world_sim.sim.scenario", "world_sim.scenario")
for r in range(rounds):
    for name, tree in (TREES.items() if r % 2 == 0 else reversed(list(TREES.items()))):
        if "bench" in what:
            cli = "swarmnav.cli" if os.path.isdir(os.path.join(tree, "swarmnav")) else "world_sim.cli"  # the older layout
            out[name]["bench"].append(json.loads(run(tree, ["-c", f"from {cli} import main; main()", "bench", "--json"])))
        if "ros" in what:
            out[name]["ros"].append(json.loads(run(tree, ["-m", "world_sim.ros_bench", "--sensors", "150", "--epochs", "40", "--repeat", "2"])))
        if "missions" in what:
            old = not os.path.exists(os.path.join(tree, "world_sim", "mission", "runner.py"))  # the layout before runner.py
            out[name]["missions"].append(json.loads(run(tree, ["-c", MISSIONS_OLD if old else MISSIONS])))
        print(f"round {r} {name} done", file=sys.stderr, flush=True)
json.dump(out, open("ab.json", "w"), indent=1)
print("raw figures in ab.json", file=sys.stderr)
table(out)
