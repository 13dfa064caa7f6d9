#!/usr/bin/env python3
"""Writes docs/baselines.md's results table from the committed report.

    python3 tools/baselines_table.py [--check] [REPORT.md [DOC.md]]

Reads the report's "Final return (mean (SE) ...)" table and its "Final
return" verdicts against GAIL (docs/baselines-report/report.md by default),
and replaces what lies between the markers

    <!-- final-return-table -->
    <!-- /final-return-table -->

in the doc (docs/baselines.md) with one row per task, D_N and N: each
method's mean final return over its seeds, marked by the report's verdicts
(the statistics are the report's, computed by `mgail report`; this only
lays them out); and what lies between `<!-- compute-table -->` and
`<!-- /compute-table -->` with the report's "Compute per method" table. Without the markers, or with a report whose tables are not
where this expects them, it stops with an error and writes nothing.
With `--check` it writes nothing and fails (exit status 1) when the doc's
tables are not the report's (python/tests/test_docs.py runs it).
"""

import argparse
import re
import sys
from pathlib import Path

MARKS = {"better": "▲", "worse": "▼", "equivalent": "="}


def table_lines(lines, heading):
    """The lines of the first Markdown table after `heading`, as they are."""
    try:
        start = next(i for i, l in enumerate(lines) if l.strip() == heading)
    except StopIteration:
        sys.exit(f"the report has no heading {heading!r}")
    table = []
    for line in lines[start + 1 :]:
        if line.startswith("|"):
            table.append(line)
        elif table:
            break
    if len(table) < 3:
        sys.exit(f"the report has no table under {heading!r}")
    return table


def table_after(lines, heading):
    """The header and the rows (lists of cells) of that table."""
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in table_lines(lines, heading)]
    return rows[0], rows[2:]


def verdicts(lines):
    """(task, D_N, N, method) -> mark, from the final return's verdicts."""
    # "### Final return" heads a table in several sections: the verdicts'
    # is the one under "## Verdicts against GAIL".
    try:
        section = next(i for i, l in enumerate(lines) if l.strip() == "## Verdicts against GAIL")
    except StopIteration:
        sys.exit("the report has no verdicts against GAIL")
    header, rows = table_after(lines[section:], "### Final return")
    if header[:5] != ["task", "D_N", "N", "K", "method"]:
        sys.exit(f"unexpected verdict columns {header}")
    marks = {}
    for r in rows:
        better, same = r[5], r[6]
        mark = None
        if better.startswith("reproduced"):
            mark = "better"
        elif better.startswith("contradicted (worse)"):
            mark = "worse"
        elif same.startswith("reproduced"):
            mark = "equivalent"
        if mark:
            marks[(r[0], r[1], r[2], r[4])] = MARKS[mark]
    return marks


def mean_of(cell):
    """'1223.1 (31.0)' -> '1223.1', '**880.6 (31.7)**' -> '880.6', '–' -> '–'.

    As the report prints it: rounding its one decimal again to an integer
    would round twice (694.51 is printed 694.5, which rounds to 694)."""
    m = re.match(r"\**(-?[0-9]+\.[0-9])", cell)
    return m.group(1) if m else "–"


def short(method):
    """Method columns without their settings (the doc's text gives them)."""
    return method.split(" ")[0]


def render(report_text):
    lines = report_text.splitlines()
    header, rows = table_after(lines, "## Final return (mean (SE) over seeds; bold: best two of the row)")
    if header[:4] != ["task", "D_N", "N", "K"]:
        sys.exit(f"unexpected final-return columns {header}")
    methods = header[4:]
    marks = verdicts(lines)
    out = ["| task | D_N | N | " + " | ".join(short(m) for m in methods) + " |"]
    out.append("|---|---|---:|" + "---:|" * len(methods))
    for r in rows:
        task, dn, n = r[0], r[1], r[2]
        cells = []
        for method, cell in zip(methods, r[4:]):
            value = mean_of(cell)
            mark = marks.get((task, dn, n, method), "")
            cells.append(f"{value} {mark}".strip())
        out.append(f"| {task.removesuffix('-v5')} | {dn} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def compute(report_text):
    """The report's "Compute per method" table, as it is."""
    table = table_lines(report_text.splitlines(), "## Compute per method")
    if not table[0].startswith("| method |"):
        sys.exit(f"unexpected compute columns {table[0]}")
    return "\n".join(table)


def replace_between(text, name, table, doc):
    begin, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    if text.count(begin) != 1 or text.count(end) != 1:
        sys.exit(f"{doc}: needs exactly one {begin} and one {end}")
    head, rest = text.split(begin)
    _, tail = rest.split(end)
    return f"{head}{begin}\n{table}\n{end}{tail}"


def main():
    parser = argparse.ArgumentParser(description="Writes docs/baselines.md's tables from the committed report.")
    parser.add_argument("report", nargs="?", type=Path, default=Path("docs/baselines-report/report.md"))
    parser.add_argument("doc", nargs="?", type=Path, default=Path("docs/baselines.md"))
    parser.add_argument("--check", action="store_true", help="write nothing; fail where the doc's tables differ")
    args = parser.parse_args()
    check, report, doc = args.check, args.report, args.doc
    report_text = report.read_text()
    old = doc.read_text()
    text = replace_between(old, "final-return-table", render(report_text), doc)
    text = replace_between(text, "compute-table", compute(report_text), doc)
    if check:
        if text != old:
            sys.exit(f"{doc}: its tables are not {report}'s: run python3 tools/baselines_table.py")
        print(f"{doc}: the final-return and compute tables are {report}'s")
        return
    # Written beside the doc and renamed over it: never half a doc.
    tmp = doc.with_name(doc.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(doc)
    print(f"{doc}: wrote the final-return and compute tables from {report}")


if __name__ == "__main__":
    main()
