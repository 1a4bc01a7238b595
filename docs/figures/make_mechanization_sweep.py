"""Figure of docs/mcsp.md, "A mechanization-error study": the perfect-MESG 5-min turn flown by
``simulate`` at SLF 8, 16, 32 and 64 Hz with the midpoint and the Euler slow loop.

    PYTHONPATH=. python docs/figures/make_mechanization_sweep.py

Runs the command the page shows and keeps its figure as docs/figures/mcsp_mechanization_sweep.png;
prints the command's table.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

from click.testing import CliRunner  # noqa: E402

from micron_cov.cli import main as cli  # noqa: E402

ARGS = [
    "sweep",
    str(ROOT / "scenarios" / "mesg_study_perfect.yaml"),
    "--set",
    "simulation.slf=8 Hz,16 Hz,32 Hz,64 Hz",
    "--set",
    "simulation.mechanization.integration=midpoint,euler",
    "--output-state",
    "dv_N,dv_E,dr_N,dr_E",
    "--plot",
]


def main():
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "mech"
        res = CliRunner().invoke(cli, [*ARGS, "-o", str(out)])
        if res.exit_code:
            raise SystemExit(res.output)
        print(res.output, end="")
        shutil.copyfile(out / "sweep.png", HERE / "mcsp_mechanization_sweep.png")


if __name__ == "__main__":
    main()
