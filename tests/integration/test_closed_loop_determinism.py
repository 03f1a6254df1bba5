"""budget_mode = "iterations": a closed-loop flight does not depend on the machine's load -- two flights of
the same choices give the same summary, field for field (wall-clock fields aside)."""
import json

from ground_sim.cli import main

WALL = ("wall_time_s", "guidance_max_latency_s", "control_overruns", "max_cycle_s", "faults", "task_errors",
        "cycle_slips", "manifest")        # the manifest records when and where the command ran


def test_deterministic_flights_are_identical(capsys):
    outs = []
    for _ in range(2):
        rc = main(["sim", "--deterministic", "--t-max", "35", "--json"])
        outs.append(json.loads(capsys.readouterr().out))
        assert rc == 1                                      # 35 s of a ~60 s flight: not landed, exit 1
    # the manifest says how each was made (start time, load): it differs by design, and names the mode
    assert all(o["manifest"]["guidance"]["mode"] == "deterministic" for o in outs)
    a, b = ({k: v for k, v in o.items() if k not in WALL + ("manifest",)} for o in outs)
    assert a == b
    assert a["ended_by"] == "time_limit" and a["touchdown_time_s"] is None
    assert a["guidance_updates"] >= 3 and a["final_mode"] == "powered_descent"
