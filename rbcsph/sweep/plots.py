"""``DIR/sweep_nusselt.png``: Nu against the first varied key, one line per value of the others,
with an optional reference drawn beside it (``--reference ref.csv``).

The reference file is a CSV: the first column is the first varied key's value, each further
column one reference series, named by the header line (a file without a header: "reference").
"""

from __future__ import annotations

import csv
from pathlib import Path

from rbcsph.sweep.spec import SweepError

PLOT = "sweep_nusselt.png"


def _number(text) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def read_reference(path) -> dict[str, list[tuple[float, float]]]:
    """{series name: [(x, Nu), ...]} of a reference CSV; a bad file is a SweepError (exit 2)."""
    try:
        lines = [row for row in csv.reader(Path(path).read_text().splitlines()) if row and row[0].strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"--reference {path}: cannot read ({exc})") from None
    lines = [row for row in lines if not row[0].lstrip().startswith("#")]
    header = ["x", "reference"]
    if lines and _number(lines[0][0]) is None:
        header, lines = [h.strip() for h in lines[0]], lines[1:]
    series: dict[str, list] = {}
    for number, row in enumerate(lines, start=1):
        values = [_number(v) for v in row]
        if len(values) < 2 or any(v is None for v in values):
            raise SweepError(f"--reference {path}: row {number} is not a row of numbers: {','.join(row)}")
        for k, value in enumerate(values[1:], start=1):
            name = header[k] if k < len(header) else f"reference {k}"
            series.setdefault(name, []).append((values[0], value))
    if not series:
        raise SweepError(f"--reference {path}: no rows")
    return series


def _groups(rows: list[dict], keys: list[str]) -> dict[str, list[tuple[float, dict]]]:
    """Completed rows by the values of the keys after the first, each sorted by the first key."""
    groups: dict[str, list] = {}
    for row in rows:
        x = _number((row.get("varied") or {}).get(keys[0]))
        if row.get("status") != "completed" or x is None or row.get("nusselt_bottom") is None:
            continue
        label = ", ".join(f"{k}={row['varied'].get(k)}" for k in keys[1:])
        groups.setdefault(label, []).append((x, row))
    return {label: sorted(points, key=lambda p: p[0]) for label, points in groups.items()}


def nusselt_plot(directory, rows: list[dict], keys: list[str], title: str, reference: dict | None = None):
    """The figure, or None when no completed member has a numeric first key."""
    if not keys:
        return None
    groups = _groups(rows, keys)
    if not groups:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for k, (label, points) in enumerate(groups.items()):
        x = [p[0] for p in points]
        plates = [0.5 * (p[1]["nusselt_bottom"] + p[1]["nusselt_top"]) for p in points]
        volume = [p[1]["nusselt_volume"] for p in points]
        colour = f"C{k % 10}"
        ax.plot(x, plates, "o-", color=colour, lw=1.4, label=f"{label or 'plates'}" + (" (plates)" if label else ""))
        ax.plot(x, volume, "x:", color=colour, lw=1.0, label=f"{label + ' ' if label else ''}(volume)")
    for k, (name, points) in enumerate((reference or {}).items()):
        points = sorted(points)
        ax.plot([p[0] for p in points], [p[1] for p in points], "s--", color="0.2" if k == 0 else f"C{k + 5}",
                mfc="none", lw=1.0, label=name)
    xs = [p[0] for points in groups.values() for p in points]
    if min(xs) > 0 and max(xs) / min(xs) >= 10:
        ax.set_xscale("log")
    ax.set_xlabel(keys[0])
    ax.set_ylabel("Nu (mean over the averaging window)")
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    from rbcsph.output.files import atomic_path

    path = Path(directory) / PLOT
    with atomic_path(path) as temporary:
        fig.savefig(temporary, format="png", dpi=130)
    plt.close(fig)
    return path
