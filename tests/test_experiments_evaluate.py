"""Evaluation over worker processes: a trial's outcome depends on its seed alone, not on how the
trials are spread over workers (or which trial a worker ran before)."""

from __future__ import annotations

from tdhl.experiments.evaluate import EvalConfig, evaluate


def test_trials_give_the_same_records_on_one_worker_and_on_two() -> None:
    config = EvalConfig(algo="random", task="peg_in_hole", trials=4, seed=5, timeout_s=3.0)
    keys = ("trial", "success", "reason", "episode_reward", "low_level_steps", "options")

    def outcome(workers: int) -> list[tuple[object, ...]]:
        out = evaluate(config, workers=workers, return_records=True, progress=workers > 1)
        assert out["workers"] == workers and out["trials"] == 4
        return [tuple(r.get(k) for k in keys) for r in out["records"]]

    one = outcome(1)  # trials 0-3 in turn on one env
    two = outcome(2)  # trials 0, 2 on one worker and 1, 3 on the other
    assert one == two
    assert len({r[0] for r in one}) == 4


def test_failure_reasons_are_tallied_by_kind_without_their_numbers() -> None:
    from tdhl.experiments.evaluate import failure_kind

    assert (
        failure_kind("crushed: peak sustained pad force 87.3 N >= damage force 7.2 N") == "crushed"
    )
    assert failure_kind("insertion depth -5.6 mm") == "insertion depth"
    assert failure_kind("insertion depth 18.3 mm; force limit: 51.0 N") == "insertion depth"
    assert failure_kind("lift 30 mm < 50") == "lift"
    assert failure_kind("placement error 12.5 mm") == "placement error"
    assert failure_kind("the table was not felt") == "the table was not felt"
    assert failure_kind("timeout") == "timeout"
    assert failure_kind(None) == "None"
