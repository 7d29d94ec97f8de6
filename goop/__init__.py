"""goop, the application: the ``goop`` command (:mod:`goop.cli`), the Table I study
(:mod:`goop.benchmark`), training (:mod:`goop.training`), evaluation (:mod:`goop.evaluation`),
videos (:mod:`goop.video`) and figures (:mod:`goop.figures`).

Light at import time: CasADi, Stable-Baselines3 and matplotlib load inside the functions that
need them.
"""
