"""The thesis's layer: the reproduction of the 2022 AF-STSMC thesis, built on the core
(model, control, simulation, scenario, experiment, study, report) and imported only by
the commands (`smcarm.cli`), never by the core (`smcarm.plugins` imports
`smcarm.thesis.quirks` by the name the package root gives it, as it loads an entry point).

* `smcarm.thesis.system` -- its system from the core's classes: `arm` (Table 5.2,
  and the printed and code models), `friction`, `reference`, `motor`;
* `smcarm.thesis.tables` -- what the thesis printed: Tables 5.5-5.6 and its textual
  bounds (data only);
* `smcarm.thesis.quirks` -- the published code's errors as thesis variants of the four
  laws (registered as variants of the core's laws; a scenario's ``quirks`` builds them);
* `smcarm.thesis.figures` -- the Chapter 5 figure set: which plot draws each figure,
  its caption and file name;
* `smcarm.thesis.reproduce` -- the reproduction: the presets' runs, the convergence
  study, the quirk and gain-reading variants, the records the explanation search reads;
* `smcarm.thesis.claims` -- the thesis's claims decided from those numbers, and what
  the printed tables imply;
* `smcarm.thesis.explain` -- the search for where the printed index values come from;
  `smcarm.thesis.explain_report` -- its section of the report;
* `smcarm.thesis.robustness` -- ``smcarm reproduce --robustness``: is AF-STSMC more
  robust across the thesis's uncertainty;
* `smcarm.thesis.report` -- the reproduction report (Markdown and HTML, figures,
  metrics.json, explanations.json).
"""

from smcarm.thesis.system import arm, friction, motor, reference  # noqa: E402,F401
