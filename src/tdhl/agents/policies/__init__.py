"""Per-task option choices of the calibration agents: ``oracle_choice(task)`` (privileged) and
``scripted_choice(task, obs)`` (hand-set tactile thresholds on the observation only)."""
