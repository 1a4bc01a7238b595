"""``python -m micron_cov``: the same command line as ``micron-cov``."""

from micron_cov.cli import main

if __name__ == "__main__":
    main(prog_name="micron-cov")
