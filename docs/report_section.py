"""Print one section of a study's report.md, without its images, for docs/results.md.

    python docs/report_section.py runs/quick/report.md circuit/val
    python docs/report_section.py runs/seed002/report.md "The RC-car thesis's Table 1" --first-table

The section is the one whose ``## `` heading starts with the given text, up to the next
heading; ``--first-table`` keeps only its first table (the summary, not the intervals).
"""

from __future__ import annotations

import sys
from pathlib import Path


def section(text: str, heading: str, first_table: bool = False) -> list[str]:
    lines, out, inside = text.splitlines(), [], False
    for line in lines:
        if line.startswith("## "):
            if inside:
                break
            inside = line[3:].startswith(heading)
            continue
        if inside and not line.startswith("!["):
            out.append(line)
    if not inside and not out:
        raise SystemExit(f"no section '## {heading}' in the report")
    if first_table:  # from the first table row to the first line after it that is not one
        start = next((i for i, line in enumerate(out) if line.startswith("|")), len(out))
        end = next((i for i in range(start, len(out)) if not out[i].startswith("|")), len(out))
        out = out[start:end]
    return "\n".join(out).strip("\n").splitlines()


if __name__ == "__main__":
    report, heading = Path(sys.argv[1]), sys.argv[2]
    if not report.is_file():
        raise SystemExit(f"{report}: no such report (run the study first)")
    print("\n".join(section(report.read_text(), heading, "--first-table" in sys.argv)))
