"""Redundantly actuated planar parallel robots from Python.

The robot of the paper (three two-link branches, Table I) and others like it, simulated on the
rapier engine and checked against an independent analytic model (eqs. 1-8); the neural PD
controller (eqs. 18, 20), the model-based baselines and laws written in Python; sweeps, the task
suite, a stepping simulation, a batched rollout and a Gymnasium environment
(``parallel_npd.gym``). Every array is a numpy array; units are SI (m, kg, s, N m) and angles
are in radians.

One ``Scene`` for every kind of robot: a point robot's task vectors are ``(x, y)``, a platform
robot's ``(x, y, psi)``, and every array follows the scene's dimension.

>>> import parallel_npd as npd
>>> scene = npd.Scene.open("tuned")
>>> result = scene.run(model="analytic", duration=1.0)
>>> result["traces"]["analytic"]["x"].shape[1]
2
>>> npd.Scene.open("four_rrr").kind
'platform'
"""

from ._native import (
    OutputError,
    Robot,
    Scene,
    SceneError,
    Sim,
    __version__,
    build_info,
    calibrate,
    collect,
    excite,
    identify_dynamics,
    laws,
    merge,
    read_measurements,
    read_samples,
    read_summary,
    register_law,
    rollout,
    shipped,
    suite,
    sweep,
    write_measurements,
)

__all__ = [
    "OutputError",
    "Robot",
    "Scene",
    "SceneError",
    "Sim",
    "__version__",
    "build_info",
    "calibrate",
    "collect",
    "excite",
    "identify_dynamics",
    "laws",
    "merge",
    "read_measurements",
    "read_samples",
    "read_summary",
    "register_law",
    "rollout",
    "shipped",
    "suite",
    "sweep",
    "write_measurements",
]
