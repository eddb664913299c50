"""Every claimed ordering of the given studies in one table, for docs/results.md.

    python docs/claims_table.py seed000=results/seed000 seed003=results/seed003

Each argument is a study and its folder, NAME=DIR as in ``drivelab study NAME --out DIR``:
the study file's ``claims:`` recomputed from the runs in DIR exactly as the study's report
computes them, one row per pair, with the hours of training the pair's runs took. A study
without a finished run is an error, so a clone without the outputs keeps the published table.
"""

from __future__ import annotations

import sys
from pathlib import Path

from drivelab.study import plan, read_study
from drivelab.study.report import claim_tables, collect, md_table


def rows(name: str, folder: Path) -> list[list[str]]:
    try:
        study = read_study(name)
    except (OSError, ValueError) as e:
        raise SystemExit(f"{name}: {e}")
    entries = collect(study, plan(study, folder))
    if not entries:
        raise SystemExit(f"{folder}: no finished run of study {name} here")
    by_name = {e.name: e for e in entries}

    def training_hours(*learners: str) -> str:
        """The training time of the runs compared (``train_s`` spans a run's resumes; the
        evaluations are not counted)."""
        return f"{sum(r['train_s'] for n in learners if n in by_name for r in by_name[n].results.values()) / 3600:.1f}"

    out = []
    for claim in claim_tables(study, entries):
        for k, (row, v) in enumerate(zip(claim["rows"], claim["verdicts"])):
            pair, diff, ci = row[0], row[3], row[4]
            decided = v["verdict"] in ("supported", "contradicted")
            out.append([f"`{name}`" if k == 0 else "", claim["text"] if k == 0 else "", pair,
                        " vs ".join(map(str, v["n"])), training_hours(v["better"], v["worse"]),
                        diff if ci == "-" else f"{diff} {ci}",
                        f"**{v['verdict']}**" if decided else v["verdict"].split(" at ")[0]])
    return out


def main(argv: list[str]) -> int:
    if not argv:
        raise SystemExit(__doc__)
    header = ["study", "claim", "pair", "runs a side", "training (h)", "difference [95 % CI]", "verdict"]
    table = []
    for arg in argv:
        name, sep, folder = arg.partition("=")
        if not sep or not name or not folder:
            raise SystemExit(f"{arg!r}: expected NAME=DIR (a study and its --out folder)")
        table += rows(name, Path(folder))
    print("\n".join(md_table(header, table)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
