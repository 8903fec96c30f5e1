"""The report's section on where the printed index values come from: the rule of the
search (`smcarm.thesis.explain`), its findings in plain words with their numbers, and
its tables, as a `smcarm.report.document.Document` section or Markdown."""

from __future__ import annotations

import numpy as np

from smcarm.thesis.explain import (JITTER, LABELS, MIN_CARRIED, TOL, Explanation, exchange_text,
                                   ratio_text)
from smcarm.thesis.tables import POSITION_ERROR_BOUND

TITLE = "Where the printed index values come from"


def _f(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.4g}"


def summary_line(ex: Explanation) -> str:
    n = ex.counts()
    return (f"printed index values explained by a reading that holds for a whole row or column "
            f"of Tables 5.5–5.6: {n['group'] + n['carried']} of {len(ex.records)} (section "
            f"'{TITLE}')")


def conclusions(ex: Explanation) -> list[str]:
    """The findings in plain words, each with its numbers."""
    n = ex.counts()
    out = [f"{n['group'] + n['carried']} of {len(ex.records)} printed values are explained by a "
           f"reading that holds for a whole row or column ({n['group']} inside the accepted "
           f"group, {n['carried']} carried over to the other link); {n['as printed']} more "
           f"{'is' if n['as printed'] == 1 else 'are'} matched as printed by one run only; "
           f"{n['none']} fit no reading."]
    for g in ex.groups:  # the headline, in plain words
        if not g["accepted"] or g["kind"] != "column":
            continue
        recs = [r for r in ex.records if r["hypothesis"]["group"] == g["group"]]
        h = recs[0]["hypothesis"]
        words = f"our {LABELS[g['name']]} run on the {h['scenario']} preset"
        deps = set(g["departures"])
        if "gain reading" in deps:
            words += f" with the {h['gains']} gains{_gains_text(g['name'], h['gains'])}"
        if "setting" in deps:
            words += " under the ode45 setting"
        if "grid" in deps:
            words += " on the dense grid"
        if "unit" in deps:
            words += ", in degrees"
        if "exchanged link" in deps:
            words += ", with the links exchanged"
        moved = [(x["metric"], x["metric_used"]) for x in g["cells"] if x["metric"] != x["metric_used"]]
        if moved:
            words += ", with the printed table's " + exchange_text(moved).replace(
                " exchanged", " rows exchanged")
        per_link = []
        for j in (g["joint"], 3 - g["joint"]):
            rj = [r for r in recs if r["joint"] == j]
            if rj:
                dev = max(abs(r["ratio"] - 1) for r in rj)
                per_link.append(f"{len(rj)} of 4 values on link {j} within {100 * dev:.2g} %")
        out.append(f"The printed {LABELS[g['name']]} values are {words}: " + ", ".join(per_link) + ".")
    for g in ex.groups:
        if not g["accepted"]:
            continue
        best, alts = g["alternatives"][0], g["alternatives"]
        cells = "; ".join(_cell_text(x) for x in g["cells"])
        text = (f"{g['group']} ({g['kind']} of Table 5.{4 + g['joint']}) is explained by the reading "
                f"'{best['hypothesis']}'. All four within {TOL:.0%}: {cells}.")
        other = [r for r in ex.records if r["hypothesis"]["group"] == g["group"]
                 and r["hypothesis"]["support"] == "carried"]
        if other:
            text += f" The same reading on link {3 - g['joint']}: " + "; ".join(
                _cell_text(_as_cell(r)) for r in other) + "."
        sib = [r for r in ex.records if r["hypothesis"]["support"] == "none"
               and (g["kind"] == "column" and r["controller"] == g["name"]
                    or g["kind"] == "row" and r["metric"] == g["name"])]
        for r in sib:
            text += f" Printed {LABELS[r['controller']]} {r['metric']} link {r['joint']} " \
                    f"({_f(r['printed'])}) fits no reading: {r['hypothesis']['detail']}."
        ties = [a for a in alts[1:] if a["explained"] == best["explained"]
                and a["departures"] == best["departures"]]
        fewer = [a for a in alts if a["departures"] < best["departures"]]
        if ties:
            text += " Not settled by the numbers: " + "; ".join(
                f"{a['hypothesis']} explains the same {a['explained']} values (RMS log-ratio "
                f"{a['rms_log_ratio']:.2g} vs {best['rms_log_ratio']:.2g})" for a in ties) + "."
        if fewer:
            a = fewer[0]
            text += (f" With fewer departures, {a['hypothesis']} also holds for this {g['kind']} "
                     f"but matches only {a['other_link_matched']} of the 4 values on link "
                     f"{3 - g['joint']} (fewer than {MIN_CARRIED}, so none is carried over).")
        out.append(text)
    for c in ex.consistency:
        p, q = c["printed"], c["reordered"]
        fails = [what for what, bad in (("the peak-error check", q["peak"] > POSITION_ERROR_BOUND),
                                        ("the mean-time check", q["mean_time"] < 0.05)) if bad]
        verdict = ("both checks pass" if not fails else " and ".join(fails) + " still fails")
        out.append(f"{c['group']} ({verdict}): with the printed values put back under the indices this reading "
                   f"gives them, ISE/IAE (a lower bound on the peak error) is {q['peak']:.3g} rad "
                   f"(as printed {p['peak']:.3g} rad; the text says |e| < "
                   f"{POSITION_ERROR_BOUND} rad) and ITAE/IAE (the mean error time) is "
                   f"{q['mean_time']:.3g} s (as printed {p['mean_time']:.3g} s; it cannot be below "
                   f"the first grid point, 0.05 s).")
    dups = {}
    for r in ex.records:
        if r["same_printed_as"]:
            dups.setdefault(r["printed"], []).append(f"{LABELS[r['controller']]} {r['metric']} "
                                                     f"link {r['joint']}")
    for value, where in dups.items():
        out.append(f"The printed value {_f(value)} appears twice ({' and '.join(where)}): one of "
                   f"them may be copied from the other, so a match of either is weaker evidence.")
    explained = {(r["controller"], r["joint"]) for r in ex.records
                 if r["hypothesis"]["support"] in ("group", "carried")}
    bad = [g for g in ex.groups if g["kind"] == "column" and not g["accepted"]
           and (g["name"], g["joint"]) not in explained]
    if bad:
        out.append("No reading holds for " + ", ".join(g["group"] for g in bad) + ". As printed, "
                   "ours / printed for the closest preset (same index and link, 0.05 s grid) spans: " +
                   "; ".join(f"{g['group']} ({g['as_printed']['scenario']}) "
                             f"{ratio_text(min(g['as_printed']['ratios']))}–{ratio_text(max(g['as_printed']['ratios']))}"
                             for g in bad if g["as_printed"]) + ".")
    rows = [g for g in ex.groups if g["kind"] == "row"]
    if rows and not any(g["accepted"] for g in rows):
        out.append("No reading holds for any index row (one index across the four controllers).")
    b = ex.baseline
    if b:
        s, j = b["shuffled"], b["jittered"]
        out.append(f"One value alone proves nothing: {ex.single_cell} of {len(ex.records)} printed "
                   f"values match at least one one-value reading within {TOL:.0%}; with the printed "
                   f"values shuffled over the cells {s['mean_single_cell']:.1f} on average, and "
                   f"{j['mean_single_cell']:.1f} with each value jittered by a random factor up to "
                   f"×/÷{JITTER:.3g}.")
        out.append(f"Chance does not make such groups: the row/column rule explains {n['group'] + n['carried']} values "
                   f"of the real tables, and on {s['n']} shuffled tables {s['mean_cells']:.2g} on "
                   f"average (at most {s['max_cells']}; some group accepted in "
                   f"{100 * s['share_with_a_group']:.2g} % of them), on {j['n']} jittered tables "
                   f"{j['mean_cells']:.2g} (at most {j['max_cells']}; "
                   f"{100 * j['share_with_a_group']:.2g} %).")
        for rs, rj in zip(s["readings"], j["readings"]):
            out.append(f"The reading kept for {rs['group']} matches {rs['real']} of the "
                       f"{rs['cells']} printed values of its {'controller' if 'link' in rs['group'] else 'index'} "
                       f"on both links; on the shuffled tables it matches {rs['mean']:.2g} on "
                       f"average (at most {rs['max']}), on the jittered {rj['mean']:.2g} (at most "
                       f"{rj['max']}).")
    return out


def _gains_text(controller, name) -> str:
    from smcarm.control import registry
    preset = getattr(registry.CONTROLLERS.get(controller), "presets", {}).get(name, {})
    if "k_sqrt" not in preset:
        return ""
    first = [float(np.ravel(preset[k])[0]) for k in ("k_sqrt", "k_int")]  # per joint, or one
    return f" (square-root gain {first[0]:g}, integral gain {first[1]:g})"


def _as_cell(r) -> dict:
    h = r["hypothesis"]
    return {"controller": r["controller"], "joint": r["joint"], "metric": r["metric"],
            "metric_used": h["metric_used"], "joint_used": h["joint_used"], "printed": r["printed"],
            "ours": r["ours"], "ratio": r["ratio"]}


def _cell_text(x) -> str:
    used = x["metric_used"] + ("" if x.get("joint_used", x["joint"]) == x["joint"]
                               else f" link {x['joint_used']}")
    what = f"our {used}" if used != x["metric"] else "ours"
    return (f"printed {LABELS[x['controller']]} {x['metric']} {_f(x['printed'])}, {what} {_f(x['ours'])} "
            f"({ratio_text(x['ratio'])})")


def rule_text(ex: Explanation) -> str:
    return (
        "Each printed value was compared with our numbers under the readings a careful reader "
        "would try: another index (any exchange of the IAE, ITAE, ISE and ITSE rows), the other "
        "link, the dense grid instead of the thesis's 0.05 s grid, the ode45 setting (continuous "
        "Dormand–Prince at ode45's default tolerances) instead of the preset's own, another named "
        "gain set of the super-twisting controllers (ST-SMC: table-5.4, table-5.4-code-reading; "
        "AF-STSMC: table-5.3, table-5.3-code-reading, appendix), and degrees instead of radians "
        "(IAE and ITAE × 180/π, ISE and ITSE × (180/π)²), on any preset. A reading counts only "
        "if it holds for a whole column (one controller's four indices on one link) or a whole "
        f"row (one index across the four controllers on one link, each with its preset's own "
        f"gains): every printed value in it within {TOL:.0%} of ours under that one reading. "
        "Of the readings that hold for a group, the one kept is the one that also explains the "
        "most values of the same controller (or index) on the other link, then the one with the "
        "fewest departures from the printed reading, then the closest (RMS of log(ours / "
        "printed)); it is tried unchanged on the other link, and where it matches at least "
        f"{MIN_CARRIED} of the four values there, those are 'carried over'. {ex.n_hypotheses} group readings were searched. The chance "
        "baseline runs the same search on tables without structure: the printed values shuffled "
        "over the 32 cells, or each multiplied by a random log-uniform factor.")


def add_section(doc, ex: Explanation) -> None:
    """Append the section to a `smcarm.report.document.Document`."""
    doc.h(1, TITLE)
    doc.p(rule_text(ex))
    doc.bullets(conclusions(ex))
    rows = []
    for g in ex.groups:
        verdict = (f"holds ({g['n_accepted']} readings)" if g["accepted"]
                   else "no reading holds; closest")
        ap = g["as_printed"]
        rows.append([g["group"], g["kind"], verdict, g["hypothesis"],
                     ", ".join(ratio_text(x["ratio"]) for x in g["cells"]),
                     "–" if ap is None else f"{ap['scenario']}: " + ", ".join(ratio_text(x) for x in ap["ratios"])])
    doc.table(["group", "kind", "verdict", "reading", "ours / printed under it",
               "as printed (closest preset)"], rows,
              "Every column (a controller, indices IAE, ITAE, ISE, ITSE) and row (an index, "
              "controllers SMC, ST-SMC, AF-SMC, AF-STSMC) of Tables 5.5–5.6")
    rows = [[f"{LABELS[r['controller']]} link {r['joint']}", r["metric"], r["printed"], r["ours"],
             r["ratio"], r["hypothesis"]["kind"],
             f"{r['hypothesis']['metric_used']} link {r['hypothesis']['joint_used']}, "
             f"{r['hypothesis']['scenario']}, {r['hypothesis']['setting']}, "
             f"gains {r['hypothesis']['gains'] or '–'}, grid {r['hypothesis']['grid']}, "
             f"{r['hypothesis']['unit']}", r["hypothesis"]["support"]] for r in ex.records]
    doc.table(["value", "index", "printed", "ours", "ratio", "kind", "our number", "support"], rows,
              "Each printed value and the number that explains it (explanations.json); 'none': "
              "ours is the closest as-printed number of any preset")


def markdown_section(ex: Explanation) -> str:
    """The section as Markdown."""
    from smcarm.report.document import Document
    doc = Document(TITLE)
    add_section(doc, ex)
    return doc.markdown().split("\n", 2)[2]
