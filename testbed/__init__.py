"""The testbed's application layer (issue 16): what drives the simulator, the perception
code and the planners together on scenes.

* :mod:`testbed.evaluate`: run a method over a drive and score every frame against the
  analytic ground truth (``safetymap evaluate``);
* :mod:`testbed.demo`: the ``safetymap demo`` report;
* :mod:`testbed.benchmarks`: the ``safetymap bench`` figures (SPEC §12);
* :mod:`testbed.testing`: regression testing on synthetic worlds (cached drives,
  baselines, the method protocol and the ``pytest11`` plugin).

Layers (``pyproject.toml``, import-linter): this package sits above :mod:`urbannav`,
:mod:`sim`, :mod:`safetymap`, :mod:`planners` and :mod:`scenes`, and below
:mod:`experiments` and the command line (:mod:`safetymap_cli`).
"""
