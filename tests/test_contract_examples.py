"""The scenario contract's example of the navigation computer's implementation, as docs/scenario.md
states it, loads and flies: every key at the contract's value."""

from __future__ import annotations

import yaml
from click.testing import CliRunner
from lab import ROOT

from micron_cov.cli import main
from micron_cov.scenario.loader import scenario_from_dict


def _implementation_example():
    text = (ROOT / "docs" / "scenario.md").read_text(encoding="utf-8")
    start = text.index("The contract's example of the block")
    block = text[text.index("```yaml\n", start) + 8 :]
    return yaml.safe_load(block[: block.index("```")])


def test_the_implementation_example_loads_with_every_key_as_written():
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc.update(_implementation_example())
    sim = scenario_from_dict(doc).simulation
    assert (sim.tlf, sim.flf, sim.slf, sim.start) == (256.0, 64.0, 16.0, "truth")
    impl = sim.implementation
    assert (impl.integration, impl.projection, impl.arithmetic) == ("midpoint", "average", "float64")
    assert impl.accelerometer_quantum == 0.0 and impl.readout_quantum == 0.0
    assert sim.vibration.phase == 0.0


def test_the_implementation_example_flies(tmp_path):
    doc = yaml.safe_load((ROOT / "scenarios" / "lab_anaheim.yaml").read_text())
    doc["instruments"] = str(ROOT / "models" / "mesg_nominal.yaml")
    doc["time"] = {"duration": "4 s", "step": "1 s"}
    doc.update(_implementation_example())
    path = tmp_path / "impl.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True), encoding="utf-8")
    res = CliRunner().invoke(main, ["simulate", str(path), "--seed", "1", "-o", str(tmp_path / "out"), "-q"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "out" / "errors.csv").exists()
