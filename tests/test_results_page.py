"""scripts/results_page.py: the closing line of a sweep log, never its opening line."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _module():
    spec = importlib.util.spec_from_file_location("results_page", ROOT / "scripts" / "results_page.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_sweep_lines_take_the_closing_line_only(tmp_path: Path) -> None:
    mod = _module()
    opening = "sweep: 336 run(s), 7.56e+08 evaluations, backend process -> out/x\n"
    bar = "runs:  19%|#         | 63/336 [16:29<5:47:44, 76.43s/run]\r"
    done = tmp_path / "done.log"
    done.write_text(opening + bar + "sweep: 273 run(s) in 2850.9 s (0.10 runs/s, 2.16e+05 evals/s), 0 failed\n")
    cut = tmp_path / "cut.log"
    cut.write_text(opening + bar)
    lines = mod.sweep_lines([done, cut])
    assert lines[0] == "`done.log`: `sweep: 273 run(s) in 2850.9 s (0.10 runs/s, 2.16e+05 evals/s), 0 failed`"
    assert lines[1] == "`cut.log`: (no closing line: not finished)"


def test_page_lists_the_figures_once_with_links_from_docs(tmp_path: Path) -> None:
    """The report's own image links (relative to its folder) are dropped with their now empty
    section; the page lists the figures once, relative to the page."""
    mod = _module()
    figs = tmp_path / "docs" / "img" / "x"
    figs.mkdir(parents=True)
    (figs / "a.png").write_bytes(b"png")
    report = tmp_path / "report.md"
    report.write_text("# report\n\n## Tables\n\n| a |\n|---|\n| 1 |\n\n## Figures\n![a](../../docs/img/x/a.png)\n")
    out = tmp_path / "docs" / "page.md"
    assert mod.main(["--report", str(report), "--figures", str(figs), "--title", "T", "-o", str(out)]) == 0
    text = out.read_text()
    assert text.count("## Figures") == 1 and "![a](img/x/a.png)" in text and "../../docs" not in text
    assert "| 1 |" in text
