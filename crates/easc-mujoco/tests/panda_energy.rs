//! The core observer's Σ ΔH_ex on the Panda under the PD law equals MuJoCo's own energy change
//! (mjENBL_ENERGY: kinetic + potential) plus what the joint damping dissipated; and the two
//! scenarios of issue 11 behave as the physics says.
#![cfg(feature = "mujoco")]
use easc_core::plant::PhysicalSystem;
use easc_core::TickRecord;
use easc_mujoco::stack::JointMove;
use easc_mujoco::Reality;

struct Balance {
    work: f64,
    delta_energy: f64,
    dissipated: f64,
}

/// Run the move through the core's System and account, tick by tick, for the observer's
/// ΔH_ex, MuJoCo's energy and the damping's dissipation `Σ b q̇(k+1)·(q(k+1) − q(k))` (MuJoCo's
/// Euler step is implicit in damping and advances q with q̇(k+1)).
fn balance(reality: Reality, period: f64) -> Balance {
    let mv = JointMove {
        period,
        ..JointMove::panda(reality)
    };
    let mut sys = mv.system().unwrap();
    let b = sys.physical_system().damping();
    let e = |s: &easc_mujoco::stack::ArmSystem<7>| {
        let p = s.physical_system();
        p.kinetic_energy() + p.potential_energy()
    };
    let e0 = e(&sys);
    let mut rec = TickRecord::default();
    let (mut work, mut dissipated) = (0.0, 0.0);
    let n = sys.total_ticks();
    let mut last_e = e0;
    for _ in 0..n {
        let q0 = sys.physical_system().q();
        last_e = e(&sys); // the state the observer samples at this tick
        sys.step(&mut rec).unwrap();
        work += rec.dh_ex; // τ(k−1)·(q(k) − q(k−1)): the interval that ended at this tick
        let p = sys.physical_system();
        let (q1, v1) = (p.q(), p.qdot());
        if sys.ticks() < n {
            for i in 0..7 {
                dissipated += b[i] * v1[i] * (q1[i] - q0[i]);
            }
        }
    }
    Balance {
        work,
        delta_energy: last_e - e0,
        dissipated,
    }
}

#[test]
fn observer_work_is_mujocos_energy_change_plus_damping() {
    for damping in [0.0, 0.5, 2.0] {
        let r = balance(
            Reality {
                damping,
                ..Reality::nominal()
            },
            1e-3,
        );
        let residual = r.work - r.delta_energy - r.dissipated;
        eprintln!(
            "damping {damping}: work {} J, ΔE {} J, dissipated {} J, residual {residual:e} J",
            r.work, r.delta_energy, r.dissipated
        );
        // the move lifts the arm: several joules in, the damping takes a real share
        assert!(r.work > 5.0, "{}", r.work);
        if damping > 0.0 {
            assert!(r.dissipated > 0.2, "damping {damping}: {}", r.dissipated);
        }
        assert!(
            residual.abs() < 1e-3 * r.work,
            "damping {damping}: work {} = ΔE {} + dissipated {} + residual {residual}",
            r.work,
            r.delta_energy,
            r.dissipated
        );
        // the balance can fail: leaving the dissipation out is far outside the bound
        if damping >= 0.5 {
            assert!((r.work - r.delta_energy).abs() > 100.0 * residual.abs());
        }
    }
}

#[test]
fn the_balance_residual_is_the_integrators_first_order_error() {
    // MuJoCo's Euler step is first order: half the step, about half the residual
    let reality = Reality {
        damping: 0.5,
        ..Reality::nominal()
    };
    let residual = |t| {
        let r = balance(reality, t);
        r.work - r.delta_energy - r.dissipated
    };
    let (a, b) = (residual(1e-3), residual(0.5e-3));
    eprintln!("residual at 1 ms {a:e} J, at 0.5 ms {b:e} J");
    assert!(a.abs() > 1e-5, "{a}");
    assert!((b / a - 0.5).abs() < 0.1, "{a} → {b}");
}

fn run(reality: Reality) -> (easc_core::Summary, JointMove<7>, [f64; 3], [f64; 3]) {
    let mv = JointMove::panda(reality);
    let mut sys = mv.system().unwrap();
    let start = sys.physical_system().last_link_com();
    let trace = sys.run().unwrap();
    let end = sys.physical_system().last_link_com();
    (sys.summarize(&trace), mv, start, end)
}

#[test]
fn ideal_move_keeps_the_tank_at_zero_and_reaches_the_goal() {
    let (s, mv, _, _) = run(Reality::nominal());
    // the physical system is the model: the budget pays each exchange exactly
    assert!(
        s.e_tank_min_window.abs() < 1e-9 && s.e_tank_max_window.abs() < 1e-9,
        "{s:?}"
    );
    assert!(s.energy_exchanged_in_window > 5.0);
    assert!(s.goal_reached.is_some_and(|t| t <= mv.duration + mv.settle));
    assert!(s.final_position_error < 1e-3, "{}", s.final_position_error);
}

#[test]
fn payload_move_drives_the_tank_negative_by_the_payloads_lift_and_lags() {
    let payload = 2.0;
    let (s, mv, start, end) = run(Reality {
        payload,
        ..Reality::nominal()
    });
    let (ideal, _, _, _) = run(Reality::nominal());
    // the energy the planner did not budget is lifting the payload, less what the arm saves by
    // sagging under it (it ends below the model, with less potential energy of its own): the
    // deficit is below the lift, and most of it
    let lift = payload * 9.81 * (end[2] - start[2]);
    assert!(lift > 1.0, "the move lifts the hand: {lift} J");
    let deficit = -s.e_tank_end_window;
    assert!(
        deficit < lift && deficit > 0.5 * lift,
        "tank deficit {deficit} J vs payload lift {lift} J"
    );
    assert!(s.e_tank_min_window < -1.0 && s.fraction_negative_window > 0.5);
    // the arm lags the plan: it is further from the model and from the goal than the ideal one
    assert!(s.max_model_deviation > 0.01, "{}", s.max_model_deviation);
    assert!(s.final_position_error > 10.0 * ideal.final_position_error.max(1e-4));
    assert!(s.final_position_error > mv.goal_tolerance && s.goal_reached.is_none());
}
