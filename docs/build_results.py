"""Rebuild the generated tables of docs/results.md from the outputs on disk.

    python docs/build_results.py            # refresh every table whose outputs exist
    python docs/build_results.py --check    # change nothing; exit 1 if a table is stale or cannot be rebuilt
    python docs/build_results.py --file F   # another file with the same markers

A generated table sits between two markers that name the command printing it:

    <!-- generated: python docs/dagger_tables.py runs/seed002 runs/dagger --table -->
    | ... |
    <!-- end generated -->

Each command only reads outputs (study folders, run folders, --json files), so the rebuild
takes seconds. ``python`` runs this interpreter and ``drivelab`` its CLI. A command that
fails - its outputs are not on this machine - leaves its table as it was and is reported,
so a fresh clone keeps the published figures; the file is replaced in one step.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN = re.compile(r"^<!-- generated: (.+?) -->\s*$")
END = "<!-- end generated -->"


def parse(text: str, name: str) -> list[tuple[int, int, str]]:
    """(first line, end-marker line, command) of every block, 0-based."""
    lines, blocks, open_at = text.splitlines(), [], None
    for i, line in enumerate(lines):
        m = BEGIN.match(line)
        if m:
            if open_at is not None:
                raise ValueError(f"{name}:{i + 1}: a generated block opens before the one at line "
                                 f"{open_at[0] + 1} ends ('{END}')")
            open_at = (i, m.group(1))
        elif line.strip() == END:
            if open_at is None:
                raise ValueError(f"{name}:{i + 1}: '{END}' without a '<!-- generated: COMMAND -->' above it")
            blocks.append((open_at[0], i, open_at[1]))
            open_at = None
    if open_at is not None:
        raise ValueError(f"{name}:{open_at[0] + 1}: the generated block is never closed ('{END}')")
    return blocks


def run(command: str) -> tuple[str | None, str]:
    """The command's stdout, or None and why it failed."""
    args = shlex.split(command)
    if args[0] == "python":
        args[0] = sys.executable
    elif args[0] == "drivelab":
        args[:1] = [sys.executable, "-m", "drivelab.cli"]
    env = {**os.environ, "COLUMNS": "200", "NO_COLOR": "1"}
    try:
        p = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, env=env)
    except OSError as e:
        return None, str(e)
    if p.returncode != 0 or not p.stdout.strip():
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        return None, f"exit {p.returncode}: {last}"
    return p.stdout.strip("\n"), ""


def rebuild(text: str, name: str) -> tuple[str, list[str], list[str]]:
    """The new text, the commands whose tables changed and those that could not run (with why)."""
    lines = text.splitlines()
    changed, failed, out, pos = [], [], [], 0
    for first, end, command in parse(text, name):
        out += lines[pos:first + 1]
        old = "\n".join(lines[first + 1:end])
        new, why = run(command)
        if new is None:
            failed.append(f"{name}:{first + 1}: {command}: {why}")
            new = old
        elif new != old:
            changed.append(command)
        out += new.splitlines() if new else []
        pos = end
    out += lines[pos:]
    return "\n".join(out) + "\n", changed, failed


def main(argv: list[str]) -> int:
    path = Path(argv[argv.index("--file") + 1]) if "--file" in argv else ROOT / "docs" / "results.md"
    shown = path.resolve().relative_to(ROOT) if path.resolve().is_relative_to(ROOT) else path
    try:
        text = path.read_text()
        new, changed, failed = rebuild(text, str(shown))
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for line in failed:
        print(f"kept (outputs not here?): {line}", file=sys.stderr)
    for command in changed:
        print(f"{'stale' if '--check' in argv else 'rebuilt'}: {command}")
    if "--check" in argv:
        return 1 if changed or failed else 0
    if new != text:
        with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as f:
            f.write(new)
        os.replace(f.name, path)
    print(f"{shown}: {len(changed)} table(s) rebuilt, {len(failed)} kept as they were")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
