"""The reproduction's schedule: steps at once as the cores allow, each after the steps it needs."""

from __future__ import annotations

import subprocess
import sys
import time

from dynobs import reproduce


def test_steps_run_two_at_a_time_a_sweep_alone_and_after_what_they_need(tmp_path, monkeypatch):
    spans: dict[str, list[float]] = {}

    def start(name, multirun, overrides, out, common):
        spans[name] = [time.perf_counter()]
        return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.6)"])

    monkeypatch.setattr(reproduce, "start_step", start)
    done = reproduce.run_steps(reproduce.STEPS, tmp_path, [], cores=2)
    assert set(done) == set(reproduce.STEPS) and all(rc == 0 for _, rc in done.values())
    ends = {n: spans[n][0] + 0.6 for n in spans}  # every step lasts 0.6 s (+ the poll interval)

    def overlap(a, b):
        return spans[a][0] < ends[b] - 0.1 and spans[b][0] < ends[a] - 0.1

    assert overlap("stability", "observer")  # the two that need nothing start together
    for sweep in ("fig10_nsnap", "fig10_k"):  # a sweep has both cores to itself
        assert not any(overlap(sweep, n) for n in spans if n != sweep)
    for name, needs in reproduce.NEEDS.items():
        assert all(spans[name][0] >= ends[d] - 0.05 for d in needs), (name, needs)
    assert overlap("compare", "control_energy")
