#!/usr/bin/env python
"""Compose a results page of docs/ from a ``uav-bench score`` report.

The page is: a title, the exact commands that regenerate it, what the sweeps printed when they
finished (runs, wall time, evaluations/s), the machine, a short reading written by hand (a file),
links to the figures, and then the score report itself (every table of ``report.md``), so the
numbers on the page are the ones the commands produce.

Example (the B = 1e4 page)::

    python scripts/results_page.py --report out/report_B1e4/report.md --figures docs/img/b1e4 \
        --sweep-log runs/sweep_B1e4.log --reading docs/readings/b1e4.md \
        --title "The study's grid at B = 1e4" \
        --command "uav-bench sweep -a study -i all -n 5,10,15,20 -B 10000 -j 2 -o out/sweep_B1e4" \
        --command "uav-bench score out/sweep_B1e3 out/sweep_B1e4 -o out/report_B1e4 --figures-dir docs/img/b1e4" \
        -o docs/results-b1e4.md
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shlex
import sys
from pathlib import Path


def sweep_lines(logs: list[Path]) -> list[str]:
    """The closing ``sweep: N run(s) in ...`` line of each sweep log (tqdm output stripped)."""
    out = []
    for log in logs:
        text = log.read_text(errors="replace").replace("\r", "\n")
        # the closing line ("sweep: N run(s) in T s ..."), not the opening one ("sweep: N run(s), E evaluations")
        found = [ln.strip() for ln in text.splitlines() if re.match(r"\s*sweep: \d+ run\(s\) in ", ln)]
        out.append(f"`{log.name}`: " + (f"`{found[-1]}`" if found else "(no closing line: not finished)"))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--report", required=True, type=Path, help="report.md written by uav-bench score")
    ap.add_argument("--figures", required=True, type=Path, help="folder of the figures (under docs/)")
    ap.add_argument("--sweep-log", action="append", default=[], type=Path, help="sweep log(s), repeatable")
    ap.add_argument("--reading", type=Path, default=None, help="Markdown file with the hand-written reading")
    ap.add_argument("--title", required=True)
    ap.add_argument("--command", action="append", default=[], help="a regenerating command, repeatable")
    ap.add_argument("--machine", default=f"{platform.machine()}, {os.cpu_count()} cores",
                    help="machine description (default: this one's architecture and core count)")
    ap.add_argument("-o", "--out", required=True, type=Path)
    args = list(sys.argv[1:] if argv is None else argv)
    a = ap.parse_args(args)

    body = a.report.read_text().split("\n", 1)[1].lstrip("\n")  # drop the report's own title
    # the report's image links are relative to its own folder: the page lists the figures itself
    body = "\n".join(ln for ln in body.splitlines() if not ln.startswith("!["))
    body = re.sub(r"\n## Figures\s*(?=\n## |\Z)", "\n", body)  # the report's figure section, now empty
    rel = os.path.relpath(a.figures, a.out.parent)
    figs = sorted(p.name for p in a.figures.glob("*.png"))
    # the docs-commands test skips a block marked long (a grid's sweep takes hours)
    lines = [f"# {a.title}", "", "Regenerate with:", "", "<!-- long: the grid's sweep (hours) -->", "```bash",
             "export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST",
             *a.command, "python scripts/results_page.py " + " ".join(shlex.quote(x) for x in args), "```", ""]
    if a.sweep_log:
        lines += ["What the sweeps printed when they finished (machine: " + a.machine + "):", ""]
        lines += [f"- {s}" for s in sweep_lines(a.sweep_log)] + [""]
    if a.reading is not None:
        lines += [a.reading.read_text().strip(), ""]
    if figs:
        lines += ["## Figures", ""] + [f"![{f[:-4]}]({rel}/{f})" for f in figs] + [""]
    lines += ["## Tables (uav-bench score)", "", body.rstrip(), ""]
    a.out.write_text("\n".join(lines))
    print(f"wrote {a.out} ({len(figs)} figures)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
