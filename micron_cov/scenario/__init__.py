"""The scenario: what an analyst describes, read once into a frozen, typed, SI value.

``loader`` reads a scenario file (YAML, through the hardened reader ``yaml_safe``) against the
key table of ``schema`` into a :class:`~micron_cov.scenario.spec.Scenario`; ``fields`` holds
the checks a Scenario made in Python meets too; ``trajectory_file`` and ``run_file`` read the
recorded trajectories and navigation runs a scenario or a command names; ``inputs`` records the
files a command read, so that its results never overwrite them.
"""
