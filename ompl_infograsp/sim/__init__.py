"""Physics checks of executed motions in MuJoCo: the MJCF generated from the project's own robot
and scene models (:mod:`.mjcf`), and an executor of guarded reaches and grasp-and-lift trials
(:mod:`.execute`). ``mujoco`` (the ``sim`` extra) is imported lazily, only by the functions that
compile or step a model, so the package imports without it."""
