"""The paper's Tables 1 and 2 in its layout, ours beside the published values.

Each table is written as CSV, Markdown and LaTeX (booktabs). The published
values are the paper's experimental ones (Tables 1-2), labelled as such and
never used as a target.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import pandas as pd

from pipeline.atomic_files import write_csv, write_text

# The PID is the paper's baseline (its ref. [13]); the paper publishes no gains for it, so ours are used.
ROW_NAME = {"smc": "Sliding modes", "pd": "Nonlinear proportional-derivative", "pid": "Baseline PID (our gains)"}
ROW_ORDER = ("smc", "pd", "pid")  # the paper's order

# Paper, Tables 1 and 2 (experiment; units inferred in docs/model.md section 8: deg s, deg s², V).
PUBLISHED = {
    "smc": {"iae": 3.2083, "itae": 2.1256, "rms_v_alpha": 5.4235, "rms_v_beta": 4.6609},
    "pd": {"iae": 3.3379, "itae": 2.9042, "rms_v_alpha": 4.8650, "rms_v_beta": 4.3569},
    "pid": {"iae": 3.6902, "itae": 3.2878, "rms_v_alpha": 4.9391, "rms_v_beta": 4.9391},
}
PUBLISHED_LABEL = "printed in the paper (its experiment)"

TABLES = {
    "table1": ("Performance indices", (("iae", "IAE [deg s]"), ("itae", "ITAE [deg s²]"),
                                       ("settle_time_band", "settling time [s]"), ("overshoot_deg", "overshoot [deg]"))),
    "table2": ("RMS of the voltages applied to the DC motors",
               (("rms_v_alpha", "RMS(V_alpha) [V]"), ("rms_v_beta", "RMS(V_beta) [V]"))),
}


def build_table(name: str, sources: Mapping[str, Mapping[str, Mapping[str, float]]],
                with_published: bool = True) -> pd.DataFrame:
    """Table ``name`` (``table1``, ``table2``) with the paper's columns, one row per controller and source.

    ``sources`` maps a source label (``"trial, paper gains, raw FD"``) to
    ``{law: {metric: value}}``; a ``<metric>_std`` entry adds a ``... std``
    column (over repeats). The paper's published (experimental) values close
    each controller's group, labelled as such.
    """
    _, cols = TABLES[name]
    has_std = any(f"{key}_std" in m for metrics in sources.values() for m in metrics.values() for key, _ in cols)
    rows = []
    for law in ROW_ORDER:
        if not any(law in m for m in sources.values()):
            continue
        groups = [(src, metrics.get(law)) for src, metrics in sources.items() if law in metrics]
        if with_published:
            groups.append((PUBLISHED_LABEL, PUBLISHED[law]))
        for src, m in groups:
            row = {"Controller": ROW_NAME[law], "Source": src}
            for key, label in cols:
                row[label] = m.get(key, float("nan"))
                if has_std:
                    row[f"{label} std"] = m.get(f"{key}_std", float("nan"))
            rows.append(row)
    return pd.DataFrame(rows)


def _merge_std(df: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    """Column names and cell texts with each ``X std`` column folded into ``X`` as 'mean ± std'."""
    names = [c for c in df.columns if not c.endswith(" std")]
    cells = []
    for _, row in df.iterrows():
        cells.append([_fmt(row[c]) + (f" ± {_fmt(row[c + ' std'])}"
                                      if c + " std" in df.columns and row[c + " std"] == row[c + " std"] else "")
                      for c in names])
    return names, cells


def to_markdown(df: pd.DataFrame, caption: str) -> str:
    """The table as Markdown; a text cell (it may come from a file) is escaped, shown as its text."""
    from pipeline.report.escape import md_text

    names, cells = _merge_std(df)
    text = [c for c in names if not pd.api.types.is_numeric_dtype(df[c])]
    cells = [[md_text(v) if name in text else v for name, v in zip(names, row)] for row in cells]
    head = "| " + " | ".join(names) + " |"
    rule = "|" + "|".join("---:" if pd.api.types.is_numeric_dtype(df[c]) else ":---" for c in names) + "|"
    body = ["| " + " | ".join(row) + " |" for row in cells]
    return f"**{caption}**\n\n" + "\n".join([head, rule, *body]) + "\n"


def to_latex(df: pd.DataFrame, caption: str, label: str) -> str:
    """A booktabs table (no pandas Styler/jinja2 needed)."""
    def tex(s: str) -> str:
        s = s.replace("_alpha", "\0a").replace("_beta", "\0b")
        for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("%", r"\%"), ("&", r"\&"), ("#", r"\#"),
                     ("^2", r"$^2$"), ("²", r"$^2$"), ("±", r"$\pm$"), ("\0a", r"$_\alpha$"), ("\0b", r"$_\beta$")):
            s = s.replace(a, b)
        return s

    names, cells = _merge_std(df)
    cols = "".join("r" if pd.api.types.is_numeric_dtype(df[c]) else "l" for c in names)
    lines = [r"\begin{table}[t]", r"\centering", rf"\caption{{{tex(caption)}}}", rf"\label{{{label}}}",
             rf"\begin{{tabular}}{{{cols}}}", r"\toprule",
             " & ".join(tex(c) for c in names) + r" \\", r"\midrule"]
    for i, row in enumerate(cells):
        grouped = i and names[0] == "Controller" and row[0] == cells[i - 1][0]
        if i and names[0] == "Controller" and not grouped:
            lines.append(r"\midrule")  # between the controllers' groups
        shown = ([""] + row[1:]) if grouped else row  # the controller named once per group
        lines.append(" & ".join(tex(c) for c in shown) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def _fmt(v: object) -> str:
    if isinstance(v, float):
        if v != v:
            return "n/a"
        return f"{v:.4f}" if v == 0 or 1e-3 <= abs(v) < 1e5 else f"{v:.4g}"
    return str(v)


def pid_gains_ours(df: pd.DataFrame) -> pd.DataFrame:
    """The PID's rows with "paper gains" read "our gains": the paper publishes no PID gains."""
    col = next((c for c in ("Controller", "law") if c in df.columns), None)
    if col is None or df.empty:
        return df
    df = df.copy()
    pid = df[col].astype(str).str.contains("PID")
    for c in df.columns:
        if c != col and not pd.api.types.is_numeric_dtype(df[c]):
            df.loc[pid, c] = df.loc[pid, c].astype(str).str.replace("paper gains", "our gains", regex=False)
    return df


def write_frame(df: pd.DataFrame, caption: str, out_dir: Path, stem: str) -> str:
    """Write ``stem``.csv/.md/.tex (booktabs) under ``out_dir``; returns the Markdown."""
    df = pid_gains_ours(df)
    write_csv(out_dir / f"{stem}.csv", df)
    md = to_markdown(df, caption)
    write_text(out_dir / f"{stem}.md", md)
    write_text(out_dir / f"{stem}.tex", to_latex(df, caption, f"tab:{stem}"))
    return md


def write_table(name: str, sources: Mapping[str, Mapping[str, Mapping[str, float]]], source_note: str,
                out_dir: Path, stem: str | None = None) -> tuple[pd.DataFrame, str]:
    """Table 1 or 2 from ``sources`` (see :func:`build_table`), written by :func:`write_frame`."""
    title, _ = TABLES[name]
    caption = f"{'Table 1' if name == 'table1' else 'Table 2'}. {title}, {source_note}"
    df = build_table(name, sources)
    return df, write_frame(df, caption, out_dir, stem or name)
