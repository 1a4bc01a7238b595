"""Which path a simulation takes, and what a user is told about it: a probe flies the path of the
run it times, and a first run on a machine says it compiles the loops."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from lab import ROOT

from micron_cov.cli import main
from micron_cov.mcsp import Rates, compiled
from micron_cov.mcsp.compiled import AMORTISED_STEPS, kernels_forced, use_kernels

WHOLE = Rates(64.0, 64.0, 16.0)


def test_a_probe_flies_the_path_of_its_run(monkeypatch):
    monkeypatch.delenv("MICRON_COV_KERNELS", raising=False)
    assert not use_kernels(WHOLE, 10) and use_kernels(WHOLE, AMORTISED_STEPS)  # auto, by the work
    with kernels_forced(True):
        assert use_kernels(WHOLE, 10)  # a probe of the first truth steps of a long run
        assert not use_kernels(Rates(100.0, 60.0, 16.0), 10**9)  # the kernels cannot fly free rates
    with kernels_forced(False):
        assert not use_kernels(WHOLE, 10**9)
    assert compiled._FORCED is None  # restored
    monkeypatch.setenv("MICRON_COV_KERNELS", "numpy")
    with kernels_forced(True):
        assert not use_kernels(WHOLE, 10**9)  # the user's choice wins


def _short_turn(tmp_path):
    doc = yaml.safe_load((ROOT / "scenarios" / "turn_5min.yaml").read_text())
    doc["time"] = {"duration": "2 s", "step": "0.25 s"}
    for key in ("instruments",):
        if isinstance(doc.get(key), str):
            doc[key] = str((ROOT / "scenarios" / doc[key]).resolve())
    path = tmp_path / "turn.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.mark.parametrize("cached", [False, True])
def test_a_first_run_says_it_compiles_the_loops(tmp_path, monkeypatch, cached):
    monkeypatch.setenv("MICRON_COV_KERNELS", "numba")
    monkeypatch.setattr(compiled, "kernels_cached", lambda: cached)
    path = _short_turn(tmp_path)
    res = CliRunner().invoke(main, ["simulate", str(path), "--trials", "3", "--seed", "1", "-o", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    said = "compiling the direct simulation's loops" in res.output
    assert said is not cached, res.output


def test_the_probe_compiles_before_it_times(monkeypatch):
    """On the compiled path the probe flies once untimed (numba imported, the kernels compiled or
    loaded), then its three timed flights; on numpy it flies the three alone."""
    import dataclasses

    from micron_cov import load_scenario
    from micron_cov.mcsp import probe

    sc = load_scenario(ROOT / "scenarios" / "turn_5min.yaml")
    sc = dataclasses.replace(sc, duration=20.0, step=1.0, output_step=1.0)
    for choice, warm in (("numba", 1), ("numpy", 0)):
        monkeypatch.setenv("MICRON_COV_KERNELS", choice)
        flights = []
        real = probe.simulate_trials

        def counted(scenario, errors, times, *args, _real=real, **kwargs):
            flights.append((len(errors), float(np.asarray(times)[-1])))
            return _real(scenario, errors, times, *args, **kwargs)

        monkeypatch.setattr(probe, "simulate_trials", counted)
        monkeypatch.setattr(probe, "PROBE_TRUTH_STEPS", 64)  # 16 slow steps of the 64/64/16 loops: 1 s
        probe.probe_cost(sc, WHOLE, chunk=4, trials=10)
        assert flights[warm:] == [(4, 0.0), (1, 1.0), (4, 1.0)] and len(flights) == 3 + warm, (choice, flights)
        monkeypatch.setattr(probe, "simulate_trials", real)


def test_a_bad_kernels_choice_is_refused_in_one_line(tmp_path, monkeypatch):
    # the variable is the user's input: typed error through the API, one line and exit 2 through the CLI
    from micron_cov.errors import ArgumentValueError

    monkeypatch.setenv("MICRON_COV_KERNELS", "fast")
    with pytest.raises(ArgumentValueError, match="MICRON_COV_KERNELS: expected numpy, numba or auto, got 'fast'"):
        use_kernels(WHOLE, 10)
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["simulate", str(_short_turn(tmp_path)), "--seed", "1", "-o", str(out)])
    assert res.exit_code == 2, res.output
    assert res.output.strip() == "micron-cov: error: MICRON_COV_KERNELS: expected numpy, numba or auto, got 'fast'"
    assert not out.exists()


def test_where_numba_cannot_cache_the_note_says_every_run_compiles(tmp_path, monkeypatch):
    # a read-only install with no writable home (tests/test_compile_cache.py flies that case in numba)
    from micron_cov import compile_cache

    monkeypatch.setenv("MICRON_COV_KERNELS", "numba")
    monkeypatch.setattr(compiled, "kernels_cached", lambda: False)
    monkeypatch.setattr(compile_cache, "cache_folder", lambda module_file: None)
    path = _short_turn(tmp_path)
    res = CliRunner().invoke(main, ["simulate", str(path), "--trials", "3", "--seed", "1", "-o", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "compiling the direct simulation's loops for this run" in res.output
    assert "every run compiles anew; set NUMBA_CACHE_DIR to a writable folder" in res.output
