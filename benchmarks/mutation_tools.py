"""Helpers of ``benchmarks/mutation.sh``: sample a cosmic-ray session and score it.

    python benchmarks/mutation_tools.py sample SESSION.sqlite N SEED
    python benchmarks/mutation_tools.py report SESSION.sqlite MODULE SOURCE.py OUT_DIR

``sample`` keeps N of the pending mutants, chosen at random with SEED, and marks
the others skipped ("not sampled"), so that ``cosmic-ray exec`` runs only those.
``report`` counts killed (a test failed, or the tests timed out), survived,
incompetent (the mutant could not run, e.g. an invalid operation for the types)
and not-run mutants, appends a line to OUT_DIR/scores.tsv and writes every
survivor, with its source line, to OUT_DIR/MODULE-survivors.txt.
"""
from __future__ import annotations

import random
import sys
from pathlib import Path

from cosmic_ray.work_db import WorkDB, use_db
from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult


def sample(session, n, seed):
    with use_db(session, WorkDB.Mode.open) as db:
        pending = sorted(db.pending_work_items, key=lambda item: item.job_id)
        if n <= 0 or n >= len(pending):
            print(f"{len(pending)} mutants, all run")
            return
        keep = {item.job_id for item in random.Random(seed).sample(pending, n)}
        skip = [item.job_id for item in pending if item.job_id not in keep]
        db.set_multiple_results(skip, WorkResult(output="not sampled",
                                                 worker_outcome=WorkerOutcome.SKIPPED))
        print(f"{len(pending)} mutants, {n} sampled (seed {seed})")


def report(session, module, source, out_dir):
    lines = Path(source).read_text().splitlines()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    counts = dict(killed=0, timeout=0, survived=0, incompetent=0, not_run=0, skipped=0)
    survivors = []
    with use_db(session, WorkDB.Mode.open) as db:
        done = {}
        for item, result in db.completed_work_items:
            done[item.job_id] = (item, result)
        for item in db.work_items:
            if item.job_id not in done:
                counts["not_run"] += 1
                continue
            _, result = done[item.job_id]
            if result.worker_outcome == WorkerOutcome.SKIPPED:
                counts["skipped"] += 1
            elif result.test_outcome == TestOutcome.SURVIVED:
                counts["survived"] += 1
                m = item.mutations[0]
                line = m.start_pos[0]
                survivors.append(f"{module}:{line}: {m.operator_name} #{m.occurrence}: "
                                 f"{lines[line - 1].strip()}")
            elif result.test_outcome == TestOutcome.INCOMPETENT:
                counts["incompetent"] += 1
            elif result.output == "timeout":
                counts["timeout"] += 1
            else:
                counts["killed"] += 1
    killed = counts["killed"] + counts["timeout"]
    run = killed + counts["survived"]
    score = 100.0 * killed / run if run else float("nan")
    (out_dir / f"{module}-survivors.txt").write_text("\n".join(sorted(survivors)) + "\n")
    scores = out_dir / "scores.tsv"
    if not scores.exists():
        scores.write_text("module\trun\tkilled\ttimeout\tsurvived\tincompetent\tnot_run\t"
                          "not_sampled\tscore_%\n")
    with scores.open("a") as fh:
        fh.write(f"{module}\t{run}\t{counts['killed']}\t{counts['timeout']}\t"
                 f"{counts['survived']}\t{counts['incompetent']}\t{counts['not_run']}\t"
                 f"{counts['skipped']}\t{score:.1f}\n")
    print(f"{module}: {killed}/{run} killed ({score:.1f} %), {counts['survived']} survived, "
          f"{counts['incompetent']} incompetent, {counts['not_run']} not run (time cap), "
          f"{counts['skipped']} not sampled or filtered; survivors in "
          f"{out_dir / (module + '-survivors.txt')}")


if __name__ == "__main__":
    cmd, *args = sys.argv[1:]
    if cmd == "sample":
        sample(args[0], int(args[1]), int(args[2]))
    elif cmd == "report":
        report(*args)
    else:
        raise SystemExit(f"unknown command {cmd!r}")
