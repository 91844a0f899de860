"""Plant known bugs one at a time in a temporary copy of the tree and check the tests catch each.

Usage (from the repository root)::

    python scripts/mutation_check.py            # every mutation
    python scripts/mutation_check.py elitism    # the ones whose name contains "elitism"

Each mutation replaces one exact piece of source text (which must occur exactly once, so a
mutation that no longer applies is reported as such instead of silently passing), then runs the
tests meant to catch it; "caught" means those tests failed. Reviewers run this for changes to
the engine (``evo/``) and the experiments (``experiments/``); it is not a CI step. Add a
mutation here whenever a review finds a bug the tests missed. Exit code 1 if any was missed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IGNORE = shutil.ignore_patterns(".git", ".venv*", "results", "__pycache__", "*.egg-info", ".*cache")


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


MUTATIONS = (
    Mutation(
        "engine passes elitism 0 instead of the configured value",
        "evo/engine.py",
        "self.reinsert(ranks_parents, ranks_offspring, n_ins, rng, c.elitism)",
        "self.reinsert(ranks_parents, ranks_offspring, n_ins, rng, 0)",
        ("tests/evo/test_wiring.py",),
    ),
    Mutation(
        "experiments score inverted (hv / true_hv)",
        "experiments/_problems.py",
        "max(1.0 - hv / true_hypervolume(problem), 0.0)",
        "max(hv / true_hypervolume(problem), 0.0)",
        ("tests/experiments/test_scoring.py",),
    ),
    Mutation(
        "extra immigrant always from the first sources",
        "evo/migration.py",
        "counts[rng.choice(s, size=extra, replace=False)] += 1",
        "counts[np.arange(extra)] += 1",
        ("tests/evo/test_wiring.py",),
    ),
    Mutation(
        "SUS last-pointer clamp removed",
        "evo/selection.py",
        "np.minimum(idx, last_positive, out=idx)",
        "pass",
        ("tests/evo/test_selection_rounding.py",),
    ),
    Mutation(
        "roulette last-pointer clamp removed",
        "evo/selection.py",
        "np.minimum(idx, int(np.flatnonzero(f > 0)[-1]), out=idx)",
        "pass",
        ("tests/evo/test_selection_rounding.py",),
    ),
    Mutation(
        "sweep budget not enforced inside a generation",
        "experiments/_budget.py",
        "allowed = max(0, min(n, self.budget - self.used))",
        "allowed = n",
        ("tests/experiments/test_sweep_faults.py::test_no_trial_evaluates_more_than_the_budget",),
    ),
    Mutation(
        "a retried sweep task asks for a new trial",
        "experiments/_sweep_trials.py",
        "    if earlier:  # RUNNING",
        "    if False:  # RUNNING",
        (
            "tests/experiments/test_sweep_faults.py::"
            "test_a_killed_worker_reruns_the_same_trial[process]",
        ),
    ),
    Mutation(
        "stale RUNNING trials never detected",
        "experiments/_trial_liveness.py",
        '    now = time.time() if now is None else now\n    worker = trial.user_attrs.get("worker_process")',
        "    return None\n    worker = None",
        (
            "tests/experiments/test_sweep_faults.py::test_a_killed_driver_leaves_no_running_trial_behind",
        ),
    ),
    Mutation(
        "torn journal tail not repaired",
        "experiments/_journal.py",
        "    repair_torn_tail(path)\n    studies = trials = 0",
        "    studies = trials = 0",
        (
            "tests/experiments/test_storage.py::test_sweep_recovers_from_a_torn_journal_and_rejects_garbage",
        ),
    ),
    Mutation(
        "query-string password not redacted",
        "experiments/_storage.py",
        "    if keys:\n        parsed = parsed.update_query_dict",
        "    if False:\n        parsed = parsed.update_query_dict",
        ("tests/experiments/test_storage.py",),
    ),
    Mutation(
        "problem fingerprint left out of the checkpoint identity",
        "evo/engine.py",
        "        if self.fingerprint is not None:\n            identity[",
        "        if False:\n            identity[",
        ("tests/evo/test_checkpoint_validation.py",),
    ),
    Mutation(
        "checkpoint digest not checked on load",
        "evo/checkpoint.py",
        "    if _digest(arrays, text) != recorded:",
        "    if False:",
        ("tests/evo/test_checkpoint_validation.py",),
    ),
    Mutation(
        "infinite objectives not treated as failures",
        "evo/engine.py",
        "infinite = np.isinf(obj).any(axis=1)",
        "infinite = np.zeros(len(obj), dtype=bool)",
        ("tests/evo/test_checkpoint_validation.py",),
    ),
    Mutation(
        "evaluations run in the C library's default allocator setting",
        "evo/backends/base.py",
        "    retain_freed_memory()\n    with pinned_blas_threads():",
        "    with pinned_blas_threads():",
        ("tests/evo/backends/test_allocator.py",),
    ),
    Mutation(
        "a lost queued-trial claim not recorded as lost",
        "experiments/_sweep_claims.py",
        "            storage.set_trial_system_attr(trial_id, name, LOST)\n",
        "",
        ("tests/experiments/test_sweep_claims.py",),
    ),
    Mutation(
        "the refinement's Jacobian skipped one residual evaluation too early",
        "problems/quadrotor/solve/projection.py",
        "self.nfev >= self.max_nfev:",
        "self.nfev >= self.max_nfev - 1:",
        ("tests/problems/quadrotor/test_projection.py",),
    ),
    Mutation(
        "a refined point that would be kept skips its final solve",
        "problems/quadrotor/scoring/generalising.py",
        "if above is not None and not float(np.mean(r_held * r_held)) < above:",
        "if above is not None:",
        ("tests/problems/quadrotor/test_generalising.py",),
    ),
    Mutation(
        "journal flock not taken",
        "experiments/_journal_lock.py",
        "                fcntl.flock(fd, fcntl.LOCK_EX)\n",
        "                pass\n",
        ("tests/experiments/test_journal_lock.py",),
    ),
    Mutation(
        "sweep: other data refused only after their class search",
        "experiments/sweep.py",
        "    if args.resume:\n        check_stored_data(settings)",
        "    if False:\n        check_stored_data(settings)",
        ("tests/experiments/test_sweep_data.py::test_other_data_behind_the_same_path_is_refused",),
    ),
    Mutation(
        "sweep: a replaced data file accepted by a trial",
        "experiments/_problems.py",
        "    if expected is not None and digest != expected:",
        "    if False:",
        (
            "tests/experiments/test_sweep_data.py::test_a_trial_refuses_a_file_replaced_during_the_sweep",
        ),
    ),
    Mutation(
        "sweep: a data set's study resumed on another problem",
        "experiments/_sweep_study.py",
        "    elif stored != fixed:",
        "    elif False:",
        ("tests/experiments/test_sweep.py::test_sweep_on_a_users_data_set",),
    ),
    Mutation(
        "identify: a GA flag on a physical method a traceback",
        "experiments/_identify_physical.py",
        '            raise UserError(\n                f"{flag}: not with --method {name} (no GA',
        '            raise RuntimeError(\n                f"{flag}: not with --method {name} (no GA',
        ("tests/experiments/test_identify_cli.py::test_user_mistakes_exit_2_with_one_line",),
    ),
    Mutation(
        "identify: --resume without a checkpoint a traceback",
        "experiments/identify.py",
        '        raise UserError(\n            f"--resume: no checkpoint',
        '        raise RuntimeError(\n            f"--resume: no checkpoint',
        ("tests/experiments/test_identify_cli.py::test_user_mistakes_exit_2_with_one_line",),
    ),
    Mutation(
        "identify: test errors computed on the training data",
        "experiments/_identify_report.py",
        '        out["test"] = _test_errors(model, validation, validate_path)',
        '        out["test"] = _test_errors(model, train, validate_path)',
        (
            "tests/experiments/test_identify_cli.py::test_smooth_ga_reports_selection_test_and_inertia_errors",
        ),
    ),
    Mutation(
        "identify: the GA path takes no --out lock",
        "experiments/identify.py",
        "    lock_output_dir(args.out)  # one run at a time in --out: refused before the class search\n",
        "",
        ("tests/experiments/test_out_lock.py::test_a_second_run_into_a_live_run_s_out_is_refused",),
    ),
    Mutation(
        "process workers outlive their driver",
        "evo/backends/orphan.py",
        "        while os.getppid() == parent:",
        "        while True:",
        (
            "tests/experiments/test_orphan_workers.py::test_workers_exit_when_the_driver_is_killed[identify]",
        ),
    ),
    Mutation(
        "flight log: quaternions read scalar last",
        "problems/quadrotor/physics/flightlog.py",
        '    angles = Rotation.from_quat(quaternions, scalar_first=True).as_euler("ZYX")[:, ::-1]',
        '    angles = Rotation.from_quat(quaternions, scalar_first=False).as_euler("ZYX")[:, ::-1]',
        (
            "tests/experiments/test_flight_log_cli.py::test_an_override_and_the_quaternion_rotor_log_give_the_same_model",
        ),
    ),
    Mutation(
        "ray: a lost node's batch not re-run",
        "evo/backends/ray.py",
        "            num_cpus=1, max_retries=self.max_retries, retry_exceptions=False",
        "            num_cpus=1, max_retries=0, retry_exceptions=False",
        ("tests/evo/backends/test_multinode.py",),
    ),
)


def run_one(mutation: Mutation) -> tuple[str, float]:
    with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
        tree = Path(tmp) / "tree"
        shutil.copytree(ROOT, tree, ignore=IGNORE)
        target = tree / mutation.path
        text = target.read_text()
        if text.count(mutation.old) != 1:
            return f"NOT APPLICABLE (source text found {text.count(mutation.old)} times)", 0.0
        target.write_text(text.replace(mutation.old, mutation.new))
        env = {**os.environ, "PYTHONPATH": str(tree), "RAY_USAGE_STATS_ENABLED": "0"}
        env.setdefault("RAY_AUTH_MODE", "disabled")
        env.setdefault("MPLBACKEND", "Agg")
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *mutation.tests],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
        )
        seconds = time.perf_counter() - start
        if proc.returncode == 1:
            return "caught", seconds
        if proc.returncode == 0:
            return "MISSED", seconds
        return f"ERROR (pytest exit {proc.returncode}): {proc.stdout[-300:]}", seconds


def main(argv: list[str] | None = None) -> int:
    wanted = (sys.argv[1:] if argv is None else argv) or [""]
    chosen = [m for m in MUTATIONS if any(w in m.name for w in wanted)]
    missed = 0
    for m in chosen:
        outcome, seconds = run_one(m)
        missed += outcome != "caught"
        print(
            f"{outcome:8s} {seconds:6.1f} s  {m.name}  ({m.path}; {', '.join(m.tests)})", flush=True
        )
    print(f"{len(chosen) - missed} of {len(chosen)} mutations caught")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
