"""The report page of ``tdetsm reproduce --html FILE``: one self-contained HTML file.

``render(content)`` turns reportcontent.py's ``Content`` (the reproduction's result, the
figures as PNG bytes, the friction fits, the open choices, the versions) into the page; it
runs nothing.  The page needs nothing but itself: the figures are inline base64 PNGs, the CSS
is in a ``<style>`` element, there is no script and no address outside the page (every link
is to an anchor in it).

Every number of a table cell carries what it is, for a program that reads the page:
``data-table`` (the scenario, or ``sweep:NAME``), ``data-row`` (the row's index in the
report's ``rows``, or the sweep value's index in ``values``), ``data-column`` (the joint or
axis), ``data-quantity`` (``ours``, ``paper`` or ``ratio``, ours / the paper's) and
``data-value`` (the number in full, as the JSON has it).  The text shows 4 significant digits
(3 for a ratio), as the terminal's tables do; the paper's values as the paper prints them.

``check_path`` refuses a page's file before anything runs; ``write`` writes it whole.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import UserInputError
from ..scenario.paths import write_whole
from .style import colours

if TYPE_CHECKING:
    from .reportcontent import Content, Figure

SUFFIXES = (".html", ".htm")
DIGITS = 4  # significant digits of our RMS figures, as report.py prints them
RATIO_DIGITS = 3
DASH = "\u2013"  # no value


def check_path(path: str | Path, option: str = "--html") -> Path:
    """The page's file, refused before anything runs: an .html or .htm file (not a folder)
    in a folder that exists."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise UserInputError(f"{option} {path}: the page's file must end in .html or .htm")
    if path.is_dir():
        raise UserInputError(f"{option} {path}: is a folder; give a file name ending in .html")
    if not path.absolute().parent.is_dir():
        raise UserInputError(f"{option} {path}: no folder {path.absolute().parent} (make it first)")
    return path


def write(path: str | Path, text: str, option: str = "--html") -> Path:
    """Write the page whole or not at all: to a temporary file beside it, then renamed (the
    temporary file is removed on failure; an OS error names the file)."""
    path = check_path(path, option)
    write_whole(path, text)
    return path


# --- numbers ------------------------------------------------------------------------------


def number(x: float | None, digits: int = DIGITS) -> str:
    """``x`` to ``digits`` significant digits, trailing zeros kept (1.190, 21.60)."""
    if x is None:
        return DASH
    if x == 0:
        return "0"
    text = f"{x:#.{digits}g}"
    return text.rstrip(".") if "e" not in text else f"{x:.{digits - 1}e}"


def paper_number(x: float | None) -> str:
    """A value of the paper, as it prints it (4.5, 0.0493)."""
    return DASH if x is None else f"{x:g}"


def ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _cell(text: str, classes: str = "num", **data) -> str:
    attrs = "".join(
        f' data-{k.replace("_", "-")}="{_e(v)}"' for k, v in data.items() if v is not None
    )
    return f'<td class="{classes}"{attrs}>{_e(text)}</td>'


def command(text: str) -> str:
    """A command the reader can run, quoted as one (the tests check each names a real one)."""
    return f'<code class="cmd">{_e(text)}</code>'


def _swatch(controller: str) -> str:
    return f'<span class="swatch" style="background:{colours([controller])[0]}"></span>'


# --- the parts ----------------------------------------------------------------------------


def comparison(rep: dict) -> str:
    """A table of the paper beside ours: per column ours, the paper's and ours / the paper's."""
    name, cols = rep["scenario"], rep["columns"]
    has_paper = any(r.get("paper_rms") for r in rep["rows"])  # Simulation Two: no numbers
    per = 3 if has_paper else 1
    head1 = "".join(f'<th colspan="{per}" scope="colgroup">{_e(c)}</th>' for c in cols)
    sub = '<th>ours</th><th class="paper">paper</th><th>ours / paper</th>'
    head2 = (sub if has_paper else "<th>ours</th>") * len(cols)
    body = []
    for k, row in enumerate(rep["rows"]):
        label = f'<th scope="row">{_swatch(row["controller"])}{_e(row["label"])}</th>'
        if row["status"] != "ok":
            t = f" at t = {row['t']:.3f} s" if row.get("t") is not None else ""
            body.append(
                f'<tr data-row="{k}">{label}<td class="failed" colspan="{per * len(cols)}">'
                f"{_e(row['status'])}{_e(t)}: {_e(row.get('message', ''))}</td></tr>"
            )
            continue
        paper = row.get("paper_rms") or [None] * len(cols)
        cells = []
        for j, c in enumerate(cols):
            ours, theirs = row["rms"][j], paper[j]
            where = {"table": name, "row": k, "column": c}
            cells.append(_cell(number(ours), quantity="ours", value=repr(ours), **where))
            if not has_paper:
                continue
            cells.append(
                _cell(
                    paper_number(theirs),
                    "num paper",
                    quantity="paper",
                    value=None if theirs is None else repr(theirs),
                    **where,
                )
            )
            q = ratio(ours, theirs)
            cells.append(
                _cell(
                    number(q, RATIO_DIGITS),
                    quantity="ratio",
                    value=None if q is None else repr(q),
                    **where,
                )
            )
        body.append(f'<tr data-row="{k}">{label}{"".join(cells)}</tr>')
    caption = f"RMS tracking error ({_e(rep['unit'])}) over the trajectory (t &ge; 0)" + (
        ": ours, the paper's, and ours / the paper's." if has_paper else ", ours."
    )
    return (
        f'<div class="scroll"><table class="compare" data-table="{_e(name)}">'
        f"<caption>{caption}</caption>"
        f'<thead><tr><th rowspan="2" scope="col">controller</th>{head1}</tr>'
        f"<tr>{head2}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"
    )


def verdict(rep: dict) -> str:
    """The paper's order of merit, and whether ours keeps it."""
    if "paper_order" not in rep:
        return ""
    order = " &gt; ".join(_e(c) for c in rep["paper_order"])
    got = rep["order_reproduced"]
    text, cls = {
        True: ("holds on every column", "ok"),
        False: ("does NOT hold on every column", "no"),
        None: ("not checked (a row did not finish)", "no"),
    }[got]
    return (
        f"<p>The paper's order of merit (largest RMS first): {order}: "
        f'<strong class="verdict {cls}" data-order="{_e(got)}">{text}</strong>.</p>'
    )


def payload_change(rep: dict) -> str:
    """Table 5: how much the payload row moves the proposed control's RMS, ours and the
    paper's (empty where the table has no payload row)."""
    rows = [r for r in rep["rows"] if r["controller"] == rep["proposed"] and r["status"] == "ok"]
    plain = rep["rows"][0]["payload"]  # the scenario's own payload: every row but the added one
    base = [r for r in rows if r["payload"] == plain]
    loaded = [r for r in rows if r["payload"] != plain]
    if not base or not loaded:
        return ""
    b, p = base[0], loaded[0]

    def change(new, old) -> str:
        if not new or not old:
            return DASH
        return ", ".join(f"{100.0 * (x / y - 1.0):+.1f} %" for x, y in zip(new, old, strict=True))

    return (
        f"<p>Table 5: with a {p['payload']:g} kg payload and the gains unchanged, the proposed "
        f"control's RMS changes by {_e(change(p['rms'], b['rms']))} (ours) and by "
        f"{_e(change(p.get('paper_rms'), b.get('paper_rms')))} (the paper's).</p>"
    )


def sweep_table(rep: dict) -> str:
    """A gamma sweep's RMS per column, the best of each column in bold."""
    key = f"sweep:{rep['scenario']}"
    values = rep["values"]
    head = "".join(f'<th scope="col" class="num">{v:g}</th>' for v in values)
    body = []
    for j, c in enumerate(rep["columns"]):
        cells = []
        for i, v in enumerate(values):
            row = rep["rms"][i]
            x = None if row is None else row[j]
            best = " best" if rep["best"][j] == v else ""
            cells.append(
                _cell(
                    DASH if x is None else number(x),
                    f"num{best}",
                    table=key,
                    row=i,
                    column=c,
                    quantity="ours",
                    value=None if x is None else repr(x),
                )
            )
        body.append(f'<tr><th scope="row">RMS {_e(c)}</th>{"".join(cells)}</tr>')
    paper = rep.get("paper_best")
    best = rep["best_overall"]
    return (
        f'<div class="scroll"><table class="sweep" data-table="{_e(key)}">'
        f"<caption>RMS tracking error ({_e(rep['unit'])}) of {_e(rep['controller'])} "
        f"against {_e(rep['param'])}; bold: the smallest of each row.</caption>"
        f'<thead><tr><th scope="col">{_e(rep["param"])}</th>{head}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table></div>"
        f"<p>Best {_e(rep['param'])} overall (smallest mean of RMS / the column's minimum): "
        f"<strong>{DASH if best is None else f'{best:g}'}</strong>"
        + (f"; the paper's: <strong>{paper:g}</strong>." if paper is not None else ".")
        + "</p>"
    )


def figure(fig: Figure) -> str:
    data = base64.b64encode(fig.png).decode("ascii")
    runs = "".join(f"<li>{command(c)}</li>" for c in fig.commands)
    return (
        f'<figure id="{_e(fig.key)}" data-figure="{_e(fig.key)}">'
        f'<img src="data:image/png;base64,{data}" alt="{_e(fig.title)}">'
        f"<figcaption><strong>{_e(fig.title)}.</strong> {_e(fig.caption)}"
        f'<span class="how">Made again by:</span><ul class="commands">{runs}</ul>'
        "</figcaption></figure>"
    )


def _joined(values: list) -> str:
    return ", ".join(number(x) for x in values)


def calibration(rows: list[dict]) -> str:
    body = []
    for r in rows:
        residual = (
            ", ".join(f"{x:+.2f} %" for x in r["residual_percent"])
            if r["residual_percent"]
            else DASH
        )
        body.append(
            f'<tr data-calibration="{_e(r["scenario"])}"><th scope="row">'
            f'<a href="#table-{_e(r["scenario"])}">{_e(r["scenario"])}</a></th>'
            f'<td class="num">{_e(_joined(r["coulomb"]))}</td>'
            f'<td class="num">{_e(_joined(r["static"]))}</td>'
            f'<td class="num">{_e(_joined(r["hsia"]) if r["hsia"] else DASH)}</td>'
            f'<td class="num paper">{_e(", ".join(paper_number(x) for x in r["paper_hsia"]))}</td>'
            f'<td class="num">{_e(residual)}</td></tr>'
        )
    refit = ", ".join(command(r["command"]) for r in rows)
    return (
        "<p>The paper gives no friction values. For each experiment with hardware numbers, "
        "the Coulomb level F_c of every joint was fitted so that Hsia's law (31), which has no "
        "correcting term, matches the paper's Hsia row: scipy's <code>least_squares</code> "
        "on log(RMS ours / RMS paper) per column, in log F_c. The breakaway level F_s keeps "
        "its ratio to F_c; viscous friction, the Stribeck velocity and everything else stay as "
        "the scenario file gives them. The fit is then frozen: the Jin and proposed rows of "
        "the tables above are predictions. Each SCARA experiment has its own fit (no single "
        "friction set matches both tables). The values below are the scenario files' as "
        "loaded for this page; the Hsia row is this reproduction's.</p>"
        '<div class="scroll"><table class="calibration"><caption>Fitted friction (N m, per '
        "joint) and the Hsia row it gives (the table's unit, per column).</caption>"
        '<thead><tr><th scope="col">experiment</th><th scope="col">F_c fitted</th>'
        '<th scope="col">F_s</th><th scope="col">Hsia ours</th>'
        '<th scope="col" class="paper">Hsia paper</th><th scope="col">ours / paper - 1</th>'
        f"</tr></thead><tbody>{''.join(body)}</tbody></table></div>"
        f'<p class="run">Fitted again (from the files\' values, printing the lines to paste '
        f"into [friction]) by: {refit}.</p>"
    )


def _values(values: dict[str, dict[str, str]]) -> str:
    """{key: {scenario: value}} as lines "key: value (scenarios); value (scenarios)"."""
    lines = []
    for key, per in values.items():
        groups: dict[str, list[str]] = {}
        for name, value in per.items():
            groups.setdefault(value, []).append(name)
        shown = "; ".join(f"{_e(v)} ({_e(', '.join(names))})" for v, names in groups.items())
        lines.append(f"<code>{_e(key)}</code> = {shown}")
    return "<br>".join(lines) if lines else DASH


def choices(rows: list[dict]) -> str:
    body = "".join(
        f'<tr><th scope="row">{_e(r["topic"])}</th><td>{_e(r["choice"])}</td>'
        f"<td>{_values(r['values'])}</td></tr>"
        for r in rows
    )
    return (
        "<p>Where the paper does not say, these are tdetsm's choices; the values are read "
        "from the scenario files as loaded for this page (docs/experiments.md gives the "
        "reasons, docs/physics.md the friction model).</p>"
        '<div class="scroll"><table class="choices"><thead><tr><th scope="col">what</th>'
        '<th scope="col">our choice</th><th scope="col">value (scenarios)</th></tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def versions(v: dict) -> str:
    body = "".join(
        f'<tr><th scope="row">{_e(k)}</th><td>{_e(x or "not installed")}</td></tr>'
        for k, x in v.items()
    )
    return (
        f'<table class="versions"><tbody>{body}</tbody></table>'
        f"<p>tdetsm's own: {command('tdetsm --version')}</p>"
    )


def summary(content: Content) -> str:
    items = []
    for t in content.report["tables"]:
        kept = {True: "kept", False: "NOT kept", None: "not checked"}
        text = kept[t["order_reproduced"]] if "paper_order" in t else "no order given"
        items.append(
            f'<li><a href="#table-{_e(t["scenario"])}">{_e(t["title"])}</a>: '
            f"the paper's order {text}</li>"
        )
    for s in content.report["sweeps"]:
        ours = DASH if s["best_overall"] is None else f"{s['best_overall']:g}"
        paper = f"; the paper's {s['paper_best']:g}" if s.get("paper_best") is not None else ""
        items.append(
            f'<li><a href="#sweep-{_e(s["scenario"])}">{_e(s["title"])}</a>: best gamma '
            f"{ours}{paper}</li>"
        )
    return f"<ul>{''.join(items)}</ul>"


CSS = """
:root { --ink: #1b1b1b; --muted: #595959; --rule: #d4d4d4; --paper: #eaf3fa; --ok: #17663a;
  --no: #a8001c; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--ink); background: #fff;
  font: 16px/1.55 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", sans-serif; }
main { max-width: 70rem; margin: 0 auto; padding: 1.5rem 1.25rem 4rem; }
h1 { font-size: 1.65rem; line-height: 1.25; margin: .5rem 0 .5rem; }
h2 { font-size: 1.3rem; margin: 2.75rem 0 .6rem; padding-bottom: .2rem;
  border-bottom: 1px solid var(--rule); }
p, li { max-width: 48rem; }
a { color: #0b5cad; }
.lede { color: var(--muted); }
nav ol { columns: 2; padding-left: 1.4rem; }
table { border-collapse: collapse; margin: .6rem 0 1rem; font-size: .92rem; }
caption { caption-side: top; text-align: left; color: var(--muted); font-size: .88rem;
  padding-bottom: .35rem; }
th, td { padding: .28rem .6rem; border-bottom: 1px solid var(--rule); text-align: left;
  vertical-align: top; }
thead th { border-bottom: 2px solid #9a9a9a; white-space: nowrap; }
th[scope=colgroup] { text-align: center; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.paper { background: var(--paper); }
td.best { font-weight: 700; }
td.failed { color: var(--no); }
table.compare tbody th, table.calibration tbody th { white-space: nowrap; }
.scroll { overflow-x: auto; }
.swatch { display: inline-block; width: .75em; height: .75em; margin-right: .45em;
  border-radius: 2px; }
.verdict.ok { color: var(--ok); }
.verdict.no { color: var(--no); }
code { font: .88em/1.4 ui-monospace, SFMono-Regular, Menlo, Consolas, monospace;
  background: #f3f3f3; padding: .06rem .3rem; border-radius: 3px; }
code.cmd { white-space: nowrap; }
p.run { margin: .3rem 0; }
figure { margin: 1.2rem 0 1.8rem; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid var(--rule); }
figcaption { color: var(--muted); font-size: .9rem; margin-top: .4rem; max-width: 56rem; }
.how { display: block; margin-top: .3rem; }
ul.commands { margin: .15rem 0 0; padding-left: 1.3rem; }
footer { margin-top: 3rem; color: var(--muted); font-size: .85rem; }
@media print { h2 { break-after: avoid; } figure { break-inside: avoid; } }
"""


def render(content: Content) -> str:
    """The page, as text (UTF-8 when written)."""
    rep = content.report
    figures: dict[str, list[Figure]] = {}
    for f in content.figures:
        figures.setdefault(f.place, []).append(f)
    nav = ['<li><a href="#sim-one">Simulation One: Figs. 3 and 5</a></li>']
    parts = [
        '<section id="sim-one"><h2>Simulation One: Figs. 3 and 5</h2>'
        "<p>The paper gives no numbers for Simulation One, only its figures: the TDE cancels "
        "the soft terms almost exactly, leaves a pulse at each reversal of the Coulomb "
        "friction, and the TSM term acts on that pulse only.</p>"
        + "".join(figure(f) for f in figures.get("sim-one", []))
        + "</section>"
    ]
    for t in rep["tables"]:
        name = t["scenario"]
        nav.append(f'<li><a href="#table-{_e(name)}">{_e(t["title"])}</a></li>')
        no_paper = not any(r.get("paper_rms") for r in t["rows"])
        parts.append(
            f'<section id="table-{_e(name)}"><h2>{_e(t["title"])}</h2>'
            f'<p class="run">Made again by: {command(content.commands[f"table:{name}"])}</p>'
            + comparison(t)
            + (
                "<p>The paper gives no numbers here, only the order of merit.</p>"
                if no_paper
                else ""
            )
            + verdict(t)
            + payload_change(t)
            + f'<p class="lede">Error: {_e(t["error"])}. Seed {t["seed"]}.</p>'
            + "".join(figure(f) for f in figures.get(f"table:{name}", []))
            + "</section>"
        )
        for s in rep["sweeps"]:
            if s["scenario"] != name:
                continue
            nav.append(f'<li><a href="#sweep-{_e(name)}">{_e(s["title"])}</a></li>')
            parts.append(
                f'<section id="sweep-{_e(name)}"><h2>{_e(s["title"])}</h2>'
                f'<p class="run">Made again by: {command(content.commands[f"sweep:{name}"])}'
                "</p>"
                + sweep_table(s)
                + "".join(figure(f) for f in figures.get(f"sweep:{name}", []))
                + "</section>"
            )
    for key, title, body in (
        ("calibration", "Calibration: what was fitted, to what", calibration(content.calibration)),
        ("choices", "Choices where the paper is silent", choices(content.choices)),
        ("versions", "Versions", versions(content.versions)),
    ):
        nav.append(f'<li><a href="#{key}">{title}</a></li>')
        parts.append(f'<section id="{key}"><h2>{title}</h2>{body}</section>')
    header = (
        "<header><h1>Jin, Jin, Chang and Choi (IJARS 2011), reproduced by tdetsm</h1>"
        '<p class="lede">&ldquo;High-Accuracy Tracking Control of Robot Manipulators Using '
        "Time Delay Estimation and Terminal Sliding Mode&rdquo;: every table of the paper "
        "beside ours, with ours / the paper's, and the figures of the paper's kinds, drawn "
        "from the same runs. The paper's values come from hardware experiments (Tables 2-5), "
        "ours from tdetsm's simulated plant, whose controllers never see its model.</p>"
        f'<p class="run">This page: {command("tdetsm reproduce --html report.html")}; the '
        f"same numbers as {command('tdetsm reproduce --json')}. Made {_e(content.made)} in "
        f"{content.seconds:.1f} s.</p>"
        f"<h2>In short</h2>{summary(content)}"
        f"<nav><h2>Contents</h2><ol>{''.join(nav)}</ol></nav></header>"
    )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        "<title>tdetsm: Jin et al. (2011) reproduced</title>\n"
        f"<style>{CSS}</style>\n</head>\n<body>\n<main>\n"
        + header
        + "\n".join(parts)
        + "<footer>Made by tdetsm "
        + _e(content.versions.get("tdetsm") or "")
        + ". Self-contained: no script, no address outside this page.</footer>\n"
        "</main>\n</body>\n</html>\n"
    )
