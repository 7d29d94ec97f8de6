"""goop, the application: the ``goop`` command (:mod:`goop.cli`), the Table I study
(:mod:`goop.benchmark`), training (:mod:`goop.training`), evaluation (:mod:`goop.evaluation`),
videos (:mod:`goop.video`) and figures (:mod:`goop.figures`).

``import goop`` registers the Gymnasium IDs of the single-agent learner views
(``gymnasium.make("goop/HighwayAmbulance-v1", others="scripted:yield")``; :mod:`goop.registration`),
as ``import highway_env`` registers highway-env's. The PettingZoo IDs (``goop/Highway-v1``, ...)
come with ``import goop_env``.

Light at import time: CasADi, Stable-Baselines3 and matplotlib load inside the functions that
need them.
"""

from goop.registration import register as _register

_register()
