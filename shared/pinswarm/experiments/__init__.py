"""Monte Carlo studies of the paper's claims (``pinswarm experiment STUDY``).

One module per study, each with a frozen ``Config``, ``run(config, jobs=, progress=, out=) -> StudyOutput``
(results document, figure writers, report text) and module-level worker functions:

* :mod:`.pin_selection` — §4.2, Table 2, Figs 6-8: Gramian vs random (vs degree) pins, paired.
* :mod:`.navigation` — §4.1, Figs 3-5: the paper-navigation run, snapshots, metric, minimal group.
* :mod:`.fragmentation` — the central claim: active splitting vs plain pinning vs informed flocking over
  random obstacle fields.
* :mod:`.delay` — the virtual node and cohesion term under link delays.
* :mod:`.missions` — the mission benchmark on generated maps (:mod:`.mission_maps`), the safe default
  vs the literal paper model vs informed flocking; its analysis and report in :mod:`.missions_report`.

Shared pieces: :mod:`.common` (seeds, the process pool, output folders), :mod:`.stats` (bootstrap,
Wilcoxon, Wilson, McNemar), :mod:`.metrics` (measures of one run), :mod:`.plots` (figures only).
"""

STUDIES = ("pin-selection", "navigation", "fragmentation", "delay", "missions")
