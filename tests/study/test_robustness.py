"""`smcarm reproduce --robustness N`: the verdict follows its rule on known numbers, and
the section in both report twins shows the numbers of the sweep it ran."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from smcarm.thesis import robustness as rb
from study_helpers import SHORT, call


def table(values: dict[str, list[float]], failed: dict[str, set] | None = None):
    rows = []
    for label, vs in values.items():
        for s, v in enumerate(vs):
            bad = s in (failed or {}).get(label, set())
            rows.append({"sample": s, "controller": label, "status": "diverged" if bad else "ok",
                         "IAE_1": np.nan if bad else v / 2, "IAE_2": np.nan if bad else v / 2})
    return pd.DataFrame(rows).sort_values(["sample", "controller"], ignore_index=True)


def test_verdict_needs_a_lower_p90_and_no_more_failures():
    names = {"smc": "SMC", "afstsmc": "AF-STSMC", "stsmc": "ST-SMC"}
    t = table({"smc": [1.0, 2.0, 3.0, 4.0], "afstsmc": [0.5, 0.6, 0.7, 3.0],
               "stsmc": [0.1, 0.1, 0.2, 0.2]})
    r = rb.compare("x", t, None, names)
    assert r.verdict == {"smc": True, "stsmc": False} and not r.answer
    assert r.wins == {"smc": 1.0, "stsmc": 0.0}
    assert r.stats["afstsmc"]["p90"] == pytest.approx(np.percentile([0.5, 0.6, 0.7, 3.0], 90))
    # lower p90 but more failures: not more robust
    t = table({"smc": [1.0, 2.0, 3.0, 4.0], "afstsmc": [0.5, 0.6, 0.7, 0.8]},
              failed={"afstsmc": {0}})
    r = rb.compare("x", t, None, names)
    assert r.verdict == {"smc": False}
    assert r.stats["afstsmc"]["failure_rate"] == 0.25


@pytest.mark.slow
def test_reproduce_robustness_section(tmp_path):
    out = tmp_path / "rep"
    rc, stdout, err = call(["reproduce", "thesis-corrected", "--no-convergence", "--no-figures",
                            "--robustness", 4, "--quiet", "--out", out,
                            *sum((["--set", s] for s in SHORT), [])])
    assert rc == 0, err
    assert "robustness (4 samples): thesis-corrected: AF-STSMC is" in stdout
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    assert "## Robustness across the thesis's uncertainty" in md
    assert "Robustness across the thesis" in html and html.rstrip().endswith("</html>")
    samples = pd.read_parquet(out / "robustness" / "thesis-corrected" / "samples.parquet")
    assert samples["sample"].nunique() == 4
    total = samples["IAE_1"] + samples["IAE_2"]
    p90 = np.percentile(total[samples["controller"] == "afstsmc"], 90)
    section = md[md.index("## Robustness across the thesis's uncertainty"):]
    row = next(line for line in section.splitlines() if line.startswith("| AF-STSMC |"))
    assert float(row.split("|")[5]) == pytest.approx(p90, rel=1e-3)
    assert re.search(r"### thesis-corrected: AF-STSMC (is|is not) more robust", md)
