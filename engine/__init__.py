"""imitate's engine: everything that computes a result, and the daemon that runs jobs (the CLI is in ``cli``).

What lives here:

- the job: ``jobspec.py`` (a run as one frozen value), ``jobtoml.py`` (job files), ``experiments.py`` (the
  paper's presets), ``contract.py`` (the methods and the stability check's settings, defined once, light);
- the GA and its objectives: ``ga.py`` (state and operators), ``objectives.py`` (the similarity objective over
  a population, its closed-form baselines), ``metrics.py`` (the concordance rate), ``evolution.py`` (one run,
  generation by generation, with the paper's three methods);
- the physics: ``sim.py`` (episodes in MuJoCo, the time to fall and the support margin), ``perturb.py``
  (the robustness perturbations), ``balance.py`` (support polygon, margins, ZMP);
- feasibility (``imitate check``): ``feasibility.py`` (joint limits, servo speed, self-collision),
  ``check.py`` (feet, balance, fall, robustness, the report);
- running jobs: ``worker.py`` (a job to its end, committing every generation), ``daemon.py`` and
  ``daemon_worker.py`` (the supervisor and its worker processes), ``versions.py``;
- reading results: ``results.py`` (a job's matrix, a motion converted by it), ``library_checks.py`` (what
  ``imitate motions --check`` reports).

``contract.py``, ``experiments.py``, ``daemon.py`` and ``results.matrix_json`` load neither numpy nor MuJoCo,
so the CLI's light commands can use them; the rest may.
"""
