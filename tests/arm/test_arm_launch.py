"""`easc launch` of the MuJoCo arm (issue 11, "every host runs them"): the sequence node (EaSC,
estimator with the MuJoCo robot model) and the loop node (gravity-compensated PD on the MuJoCo
physical system) as two `easc serve` processes over Zenoh, hosting the arm through the same
plugin binding as `easc run` (easc_mujoco::host_stack). Each launched run is compared with
`easc run` of the same model file, host against host (no figure of the arm files is written
here). Needs `eval "$(bash scripts/setup-mujoco.sh)"` and EASC_ARM_BIN.

Tolerance: the loop node ticks on its clock; a setpoint that misses its tick by more than the
grace time (half a period) is not there when the tick runs, so that tick holds the previous
setpoint and its budget is credited a tick late. Such a run is a different trajectory, by one
period of the setpoint at each such tick. When no tick ran without its setpoint (the loop's
`grace_expired` is 0, the usual case on loopback) the two hosts computed the same doubles in
the same order: every figure and the whole time series are the same, bit for bit. Otherwise
only what the network cannot change is exact (the plan's budget, the ledger, the tick count)
and the energy exchanged agrees to 1 % of the budget (one period is 0.05 % of the arm's 2 s
move; the margin covers the PD's transient after each held setpoint). With `--on-message` the
loop ticks on each setpoint, so no tick can miss one: that run is always compared exactly.
"""

import json

import pytest

# the arm binary's runner and the skip without MuJoCo (one copy, test_arm_hosts.py's)
from armrun import EXAMPLES, easc


def load(d, name="summary.json"):
    return json.loads((d / name).read_text())


def aj(v):
    return int(v)


def run_and_launch(tmp_path, model, *flags):
    ran, launched = tmp_path / "run", tmp_path / "launch"
    p = easc("run", EXAMPLES / model, "-o", ran)
    assert p.returncode == 0, p.stderr
    p = easc("launch", EXAMPLES / model, *flags, "--out", launched)
    assert p.returncode == 0, p.stderr
    return ran, launched


def assert_ledger(launched):
    s, lp = load(launched), load(launched, "loop.json")
    d = s["distributed"]
    # the loop credited exactly what the sequence sent, and rejected nothing
    assert d["credited_equals_sent"] is True, d
    assert aj(lp["credited_aj"]) == aj(d["sent_credit_aj"])
    assert aj(lp["debited_aj"]) == aj(d["sent_debit_aj"])
    assert lp["rejected"]["total"] == 0, lp["rejected"]
    assert d["interrupted"] is False
    assert s["dimension"] == 7
    # the loop's tank is the ledger's: credited − debited (initial 0), in attojoules
    t = lp["tank"]
    assert t["level_J"] == pytest.approx((aj(t["credited_aj"]) - aj(t["debited_aj"])) * 1e-18, abs=1e-12)
    return s, lp


def assert_same_run(ran, launched):
    fr, fl = load(ran)["figures"], load(launched)["figures"]
    assert fr.keys() <= fl.keys()
    for k, v in fr.items():
        assert fl[k] == v, f"{k}: launch {fl[k]} vs run {v}"
    # the time series too: same columns, same rows, same digits
    assert (launched / "timeseries.csv").read_bytes() == (ran / "timeseries.csv").read_bytes()


@pytest.mark.parametrize("model", ["arm-ideal.yaml", "arm-payload.yaml"])
def test_launch_on_message_is_the_one_process_run(tmp_path, model):
    ran, launched = run_and_launch(tmp_path, model, "--on-message")
    assert_ledger(launched)
    assert_same_run(ran, launched)


def test_launch_on_the_clock(tmp_path):
    ran, launched = run_and_launch(tmp_path, "arm-ideal.yaml")
    s, lp = assert_ledger(launched)
    fr, fl = load(ran)["figures"], s["figures"]
    # what the network cannot change: the plan (the estimator steps the robot model, not the
    # robot), the number of ticks, and the tank's balance of what was credited and exchanged
    for k in ("budget_sent_J", "preview_budget_J", "ticks", "window_end_s"):
        assert fl[k] == fr[k], k
    assert fl["e_tank_final_J"] == pytest.approx(fl["budget_sent_J"] - fl["energy_exchanged_J"], abs=1e-9)
    # the loop credited what the plan budgets: the sequence's Σ ΔH_budget, to the attojoule's rounding
    assert aj(lp["tank"]["credited_aj"]) * 1e-18 == pytest.approx(fr["budget_sent_J"], rel=1e-12)
    if lp["grace_expired"] == 0:
        assert_same_run(ran, launched)
    else:
        # some ticks held the previous setpoint (see the module's docstring)
        assert fl["energy_exchanged_J"] == pytest.approx(fr["energy_exchanged_J"], abs=0.01 * fr["budget_sent_J"])
        assert fl["final_position_error_m"] < 0.01


def test_launch_payload_tank_goes_negative_like_run(tmp_path):
    # the unmodelled payload seen from the sequence node: the loop's reports carry the tank
    # below zero in the window, as in one process (same figures when nothing was late)
    ran, launched = run_and_launch(tmp_path, "arm-payload.yaml")
    s, lp = assert_ledger(launched)
    fr, fl = load(ran)["figures"], s["figures"]
    assert fr["e_tank_min_window_J"] < 0
    assert fl["budget_sent_J"] == fr["budget_sent_J"]
    if lp["grace_expired"] == 0:
        assert_same_run(ran, launched)
    else:
        assert fl["e_tank_min_window_J"] < 0
        assert fl["energy_exchanged_J"] == pytest.approx(fr["energy_exchanged_J"], abs=0.01 * fr["budget_sent_J"])
