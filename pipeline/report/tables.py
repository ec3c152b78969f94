"""The paper's Tables 1 and 2 in its layout, ours beside the published values.

Each table is written as CSV, Markdown and LaTeX (booktabs). The published
values are the paper's experimental ones (Tables 1-2), labelled as such and
never used as a target.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import pandas as pd

from pipeline.io import write_csv, write_text

ROW_NAME = {"smc": "Sliding modes", "pd": "Nonlinear proportional-derivative", "pid": "PID"}
ROW_ORDER = ("smc", "pd", "pid")  # the paper's order

# Paper, Tables 1 and 2 (experiment; units inferred in model.md section 8: deg s, deg s^2, V).
PUBLISHED = {
    "smc": {"iae": 3.2083, "itae": 2.1256, "rms_v_alpha": 5.4235, "rms_v_beta": 4.6609},
    "pd": {"iae": 3.3379, "itae": 2.9042, "rms_v_alpha": 4.8650, "rms_v_beta": 4.3569},
    "pid": {"iae": 3.6902, "itae": 3.2878, "rms_v_alpha": 4.9391, "rms_v_beta": 4.9391},
}

TABLES = {
    "table1": ("Performance indices", (("iae", "IAE [deg s]"), ("itae", "ITAE [deg s^2]"))),
    "table2": ("RMS of the voltages applied to the DC motors",
               (("rms_v_alpha", "RMS(V_alpha) [V]"), ("rms_v_beta", "RMS(V_beta) [V]"))),
}


def build_table(name: str, metrics: Mapping[str, Mapping[str, float]], source: str) -> pd.DataFrame:
    """Table ``name`` (``table1`` or ``table2``): our values from ``source`` and the paper's."""
    _, cols = TABLES[name]
    rows = []
    for law in ROW_ORDER:
        if law not in metrics:
            continue
        row = {"Controller": ROW_NAME[law]}
        for key, label in cols:
            row[f"{label} ({source})"] = metrics[law][key]
        for key, label in cols:
            row[f"{label} (paper, experiment)"] = PUBLISHED[law][key]
        rows.append(row)
    return pd.DataFrame(rows)


def to_markdown(df: pd.DataFrame, caption: str) -> str:
    head = "| " + " | ".join(df.columns) + " |"
    rule = "|" + "|".join("---" if i == 0 else "---:" for i in range(len(df.columns))) + "|"
    body = ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return f"**{caption}**\n\n" + "\n".join([head, rule, *body]) + "\n"


def to_latex(df: pd.DataFrame, caption: str, label: str) -> str:
    """A booktabs table (no pandas Styler/jinja2 needed)."""
    def tex(s: str) -> str:
        return (s.replace("_alpha", r"$_\alpha$").replace("_beta", r"$_\beta$")
                .replace("^2", r"$^2$").replace("%", r"\%"))

    cols = "l" + "r" * (len(df.columns) - 1)
    lines = [r"\begin{table}[t]", r"\centering", rf"\caption{{{tex(caption)}}}", rf"\label{{{label}}}",
             rf"\begin{{tabular}}{{{cols}}}", r"\toprule",
             " & ".join(tex(c) for c in df.columns) + r" \\", r"\midrule"]
    lines += [" & ".join(_fmt(v) for v in row) + r" \\" for row in df.itertuples(index=False)]
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "n/a" if v != v else f"{v:.4f}"
    return str(v)


def write_table(name: str, metrics: Mapping[str, Mapping[str, float]], source: str,
                out_dir: Path, stem: str | None = None) -> tuple[pd.DataFrame, str]:
    """Write ``stem``.csv/.md/.tex under ``out_dir``; returns the frame and its Markdown."""
    title, _ = TABLES[name]
    caption = f"{'Table 1' if name == 'table1' else 'Table 2'}. {title}: {source} beside the paper's published experiment"
    df = build_table(name, metrics, source)
    stem = stem or name
    write_csv(out_dir / f"{stem}.csv", df)
    md = to_markdown(df, caption)
    write_text(out_dir / f"{stem}.md", md)
    write_text(out_dir / f"{stem}.tex", to_latex(df, caption, f"tab:{stem}"))
    return df, md
