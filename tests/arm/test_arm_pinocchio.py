"""Cross-check (issue 11): the estimator's robot models, as MuJoCo compiles easc-mujoco's model
files, against Pinocchio on the published URDFs of example-robot-data 6.0.0.

Needs `eval "$(bash scripts/setup-mujoco.sh)"` (mujoco 3.17.0, pin 4.1.0, example-robot-data)
and runs with that venv's Python: `$EASC_ARM_PYTHON -m pytest -q tests/arm`.
At random configurations and velocities: the joint-space inertia matrix M(q), the gravity
torques g(q) and the kinetic energy ½ q̇ᵀM(q)q̇ agree to 1e-9 (absolute, SI units).
"""

import os
import pathlib

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODELS = ROOT / "crates" / "easc-mujoco" / "models"
TOL = 1e-9


def robots_dir():
    d = os.environ.get("EASC_ROBOT_DATA")
    if d and pathlib.Path(d).is_dir():
        return pathlib.Path(d)
    import example_robot_data  # noqa: F401  (installs the data under the venv's cmeel prefix)
    import sysconfig

    return pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data/robots"


# name: (published URDF, joints the model file fixes at q = 0)
CASES = {
    "panda": ("panda_description/urdf/panda.urdf", ["panda_finger_joint1", "panda_finger_joint2"]),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", []),
}


def pinocchio_model(name):
    rel, locked = CASES[name]
    full = pin.buildModelFromUrdf(str(robots_dir() / rel))
    if not locked:
        return full
    ids = [full.getJointId(j) for j in locked]
    assert all(i < full.njoints for i in ids), f"{locked} not all in {rel}"
    return pin.buildReducedModel(full, ids, pin.neutral(full))


def mujoco_model(name):
    m = mujoco.MjModel.from_xml_path(str(MODELS / f"{name}.urdf"))
    return m, mujoco.MjData(m)


def mujoco_terms(m, d, q, v):
    d.qpos[:] = q
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    g = d.qfrc_bias.copy()  # C(q, 0) = g(q)
    mm = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, mm)
    d.qvel[:] = v
    mujoco.mj_forward(m, d)
    mv = np.zeros(m.nv)
    mujoco.mj_mulM(m, d, mv, v)
    return mm, g, 0.5 * v @ mv


@pytest.mark.parametrize("name", sorted(CASES))
def test_inertia_gravity_and_kinetic_energy_agree_with_pinocchio(name):
    pm = pinocchio_model(name)
    pd = pm.createData()
    m, d = mujoco_model(name)
    assert m.nv == pm.nv, f"{name}: MuJoCo has {m.nv} DOF, Pinocchio {pm.nv}"
    # the same joint order
    mj_names = [m.joint(i).name for i in range(m.njnt)]
    assert mj_names == list(pm.names)[1:]
    rng = np.random.default_rng(11)
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    worst = {"M": 0.0, "g": 0.0, "E_kin": 0.0}
    for _ in range(50):
        q = rng.uniform(lo, hi)
        v = rng.uniform(-2.0, 2.0, m.nv)
        mm, g, ek = mujoco_terms(m, d, q, v)
        pin.crba(pm, pd, q)
        mp = np.triu(pd.M) + np.triu(pd.M, 1).T
        gp = pin.computeGeneralizedGravity(pm, pd, q)
        ekp = pin.computeKineticEnergy(pm, pd, q, v)
        worst["M"] = max(worst["M"], np.max(np.abs(mm - mp)))
        worst["g"] = max(worst["g"], np.max(np.abs(g - gp)))
        worst["E_kin"] = max(worst["E_kin"], abs(ek - ekp))
        # not trivially equal: the terms are of the robot's size
        assert np.max(np.abs(gp)) > 0.1 and ekp > 1e-3
    assert all(w < TOL for w in worst.values()), f"{name}: worst differences {worst}"


def test_a_wrong_mass_is_seen():
    """The comparison can fail: 1 g more on the Panda's last link is far above the tolerance."""
    pm = pinocchio_model("panda")
    pd = pm.createData()
    m, d = mujoco_model("panda")
    last = m.nbody - 1
    m.body_mass[last] += 1e-3
    q = np.array([0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398])
    _, g, _ = mujoco_terms(m, d, q, np.zeros(m.nv))
    gp = pin.computeGeneralizedGravity(pm, pd, q)
    assert np.max(np.abs(g - gp)) > 1e-5
