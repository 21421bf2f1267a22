"""Table II's printed tables: the per-run table (a line per law under each
grasp) and the trials summary, each within LINE_WIDTH columns with its
legend under it (`drake-synergy table2`)."""

from __future__ import annotations

import textwrap

from drake_synergy.lazy import lazy_module

# Imported on first use: --help answers at once.
scenarios = lazy_module("drake_synergy.experiments.ficuciello.scenarios")
models = lazy_module("drake_synergy.hands.models")

# What every column of the trials summary means (printed under it).
SUMMARY_LEGEND = (
    (
        "held",
        "trials whose object stayed (moved < held_tolerance after the release, "
        ">= 2 fingers on)",
    ),
    ("allC", "trials with every employed finger pressing at the end"),
    (
        "allC@rel",
        "the same just before the stand's release (what the closing made, "
        "before the hold)",
    ),
    ("feas", "V* on the feasible branch"),
    ("release", "trials per release rule (frozen: all_frozen, timeout)"),
    (
        "ratio",
        "V*(centroid) / V*(gradient) per trial (both laws see the same "
        "perturbation), median [IQR]",
    ),
    (
        "lower",
        "pairs whose gradient-law V* is lower, per measure: V* (Table II's), "
        "V* touching (the employed fingers within 0.5 mm of the object model "
        "only), V* Drake (the simulation's contacts)",
    ),
    ("touching", "trials with every employed finger within 0.5 mm of the object"),
    (
        "reachable",
        "the bound of benchmarks/investigations/ficuciello_vstar_bound.py (--bounds)",
    ),
)
# The printed tables and their legends fit a terminal this wide.
LINE_WIDTH = 100


def _format(value, fmt):
    """format(value, fmt), or "-" of the same width for None."""
    if value is None:
        return "-".rjust(int(fmt.split(".")[0] or 1))
    return format(value, fmt)


# The fingers of the tripodal contact triangle.
_TRIPOD = ("thumb", "index", "middle")
# Printed under the table: what every column means.
LEGEND = (
    (
        "V*",
        "force-closure cost min_y V of the final grasp, SynGrasp-style, "
        "SynGrasp's constants (mu 0.8, f_min 1 N, f_max 30 N, k 0.01); its "
        "contact set: one contact per employed finger at its closest point to "
        "the object model, whatever the gap, the object's normals; "
        "synergy-limited internal forces E_s = E S_m S_s, w = 0; 1/N^2, "
        "smaller is better",
    ),
    (
        "regime",
        "feasible: every contact force within [f_min, f_max] and inside its "
        "friction cone (V* = sum 1/(2 sigma^2)); violated: some constraint is "
        "not met (V* ~ 1.5e8 per N^2 short)",
    ),
    ("margin N", "the worst constraint's margin (N; < 0 when violated)"),
    ("held", "moved < held_tolerance after the release, >= 2 fingers on"),
    (
        "touching",
        "the fingers pressing on the object at the end, by initial: Thumb "
        "Index Middle Ring Little (· for one that does not)",
    ),
    (
        "shape",
        "area: the tripodal thumb-index-middle contact triangle (mm2; – when "
        "one of them does not touch); line: the bipodal object centre to the "
        "thumb-index line (mm); pinch: the lateral thumb-index contacts' offset "
        "across the plate (mm; a two-finger pinch needs <= mu x thickness)",
    ),
    ("V* Drake", "V* at the simulation's contacts (those pressing > 0.05 N)"),
    (
        "depths",
        "the placement rule: how deep each employed fingertip of the "
        "pre-shape lies in the object at the start (mm; rule: 1.5-6 mm)",
    ),
    (
        "release",
        "the stand's release: once every employed finger froze (all_frozen) "
        "or at the time-out (timeout)",
    ),
)


def format_legend(entries, width: int = LINE_WIDTH) -> list[str]:
    """A legend as lines of at most ``width`` characters: each term, then its
    meaning wrapped under a hanging indent."""
    indent = max(len(term) for term, _ in entries) + 2
    lines = []
    for term, text in entries:
        lines.extend(
            textwrap.wrap(
                text,
                width=width,
                initial_indent=f"{term:{indent}s}",
                subsequent_indent=" " * indent,
            )
        )
    return lines


def _shape(row: dict) -> str:
    """The grasp-shape measure of the row's grasp type: the tripod area ("–"
    when a tripod finger does not touch), the bipodal line distance or the
    lateral pinch offset; "-" for none."""
    measures = []
    area = row.get("area_mm2")
    if area is not None:
        touching = row.get("fingers_in_contact", [])
        whole = all(f in touching for f in _TRIPOD)
        measures.append(f"area {area:.1f} mm2" if whole else "area –")
    for key, kind in (("line_distance_mm", "line"), ("pinch_offset_mm", "pinch")):
        if row.get(key) is not None:
            measures.append(f"{kind} {row[key]:.2f} mm")
    return "; ".join(measures) or "-"


def _touching(row: dict) -> str:
    """The fingers in contact as the initials of the hand's fingers, in hand
    order, "·" for one that does not touch (one fixed-width column)."""
    touching = row.get("fingers_in_contact", [])
    order = models.hand_spec(scenarios.HAND_NAME).fingers
    return "".join(f[0].upper() if f in touching else "·" for f in order)


def _by_grasp(rows: list[dict], key: str = "scenario"):
    """(grasp, its consecutive rows) in the rows' order."""
    groups: list[tuple[str, list[dict]]] = []
    for row in rows:
        if not groups or groups[-1][0] != row[key]:
            groups.append((row[key], []))
        groups[-1][1].append(row)
    return groups


def table_lines(rows: list[dict]) -> list[str]:
    """Table II as lines of at most LINE_WIDTH characters (for the shipped
    grasps): a line per grasp, under it a line per law (V* with its regime
    and margin, held, the fingers touching, the grasp's shape measure, the
    Drake-contact V*, the release rule), then the legend."""
    header = (
        f"{'grasp / law':18s} {'V* 1/N^2':>9s} {'regime':8s} {'margin N':>8s} "
        f"{'held':>5s} {'touching':8s} {'shape':15s} {'V* Drake':>8s} release"
    )
    lines = [header, "-" * len(header)]
    for grasp, group in _by_grasp(rows):
        depths = group[0].get("preshape_depths_mm") or {}
        shown = " ".join(f"{f[0].upper()} {d:.1f}" for f, d in depths.items())
        lines.append(f"{grasp}  (pre-shape depths, mm: {shown})" if shown else grasp)
        for row in group:
            lines.append(
                f"  {row['law']:16s} {_format(row['v_star'], '9.3g')} "
                f"{row.get('branch') or '-':8s} "
                f"{_format(row.get('margin_n'), '8.2f')} {str(row['held']):>5s} "
                f"{_touching(row):8s} {_shape(row):15s} "
                f"{_format(row.get('v_star_contacts'), '8.3g')} "
                f"{row.get('release_rule') or '-'}"
            )
    return [*lines, "", *format_legend(LEGEND)]


def print_table(rows: list[dict]) -> None:
    """Prints table_lines(rows)."""
    print("\n".join(table_lines(rows)))


def _quartiles(q, fmt="9.3g"):
    if q is None:
        return "-"
    return (
        f"{format(q['median'], fmt)} [{format(q['q25'], '.3g')}, "
        f"{format(q['q75'], '.3g')}]"
    )


# The release rules as the summary counts them.
_RULES = {"all_frozen": "frozen", "timeout": "timeout"}


def summary_lines(summary: list[dict]) -> list[str]:
    """Per grasp, and under it per law: median V* [IQR], held, all employed
    fingers in contact at the end and at the release, feasible, the release
    rules; per grasp the paired ratio [IQR] and the shape win rates; then the
    legend. Lines of at most LINE_WIDTH characters (for < 100 trials)."""
    lines = [
        f"{'grasp / law':18s} {'median V* [IQR]':>29s} {'held':>6s} "
        f"{'allC':>6s} {'allC@rel':>8s} {'feas':>6s} release"
    ]
    for entry in summary:
        lines.append(entry["scenario"])
        for law, s in entry["laws"].items():
            n = s["n"]
            rules = ", ".join(
                f"{_RULES.get(rule, rule)} {count}"
                for rule, count in s["release_rules"].items()
            )
            lines.append(
                f"  {law:16s} {_quartiles(s['v_star'], '.3g'):>29s} "
                f"{s['held']:>3d}/{n:<2d} {s['all_employed_in_contact']:>3d}/{n:<2d} "
                f"{s['all_employed_in_contact_at_release']:>5d}/{n:<2d} "
                f"{s['feasible']:>3d}/{n:<2d} {rules}"
            )
        ratio = _quartiles(entry["ratio"], ".3g")
        lines.append(f"  {'ratio V*(centroid)/V*(gradient)':33s} {ratio}")
        lines.extend(_measure_lines(entry))
        for key, text in (
            ("area_mm2", "tripod area larger"),
            ("line_distance_mm", "bipod line smaller"),
            ("pinch_offset_mm", "lateral pinch offset smaller"),
        ):
            if f"{key}_gradient_wins" in entry:
                lines.append(
                    f"  {text} with gradient {entry[f'{key}_gradient_wins']}"
                    f"/{entry[f'{key}_pairs']}"
                )
    return [*lines, "", *format_legend(SUMMARY_LEGEND)]


# The measures of the summary's paired comparison, as printed.
_MEASURES = (
    ("v_star", "V*"),
    ("v_star_touching", "V* touching"),
    ("v_star_contacts", "V* Drake"),
)


def _measure_lines(entry: dict) -> list[str]:
    """The summary's lines under a grasp's ratio: per measure the paired
    ratio and the gradient's wins; the employed fingers touching per law;
    the held pairs; the reachable bound against each law's median."""
    lines = []
    for key, label in _MEASURES:
        m = entry.get("measures", {}).get(key)
        if m is None:
            continue
        wins = f"{m['gradient_wins']:>2d}/{m['pairs']:<2d}"
        ratio = _quartiles(m["ratio"], ".3g")
        lines.append(f"  {label + ': gradient lower':27s} {wins} ratio {ratio}")
    touching = [
        f"{law} {s['all_employed_touching']}/{s['n']} (median "
        f"{_format((s.get('employed_touching') or {}).get('median'), '.1f')})"
        for law, s in entry["laws"].items()
        if "all_employed_touching" in s
    ]
    if touching:
        lines.append("  every employed finger touching: " + ", ".join(touching))
    held = entry.get("held_pairs")
    if held:
        lines.append(
            f"  held: by the gradient only {held['gradient_only']}, by the "
            f"centroid only {held['centroid_only']}, by both {held['both']}"
        )
    bound = entry.get("v_star_bound_subspace")
    if bound is not None:
        medians = ", ".join(
            f"{law} {_format((s['v_star'] or {}).get('median'), '.3g')}"
            for law, s in entry["laws"].items()
        )
        lines.append(f"  reachable V* (3 synergies) {bound:.3g}; medians {medians}")
    return lines


def print_summary(summary: list[dict]) -> None:
    """Prints summary_lines(summary)."""
    print("\n".join(summary_lines(summary)))
