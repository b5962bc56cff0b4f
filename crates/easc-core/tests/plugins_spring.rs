//! A new force/position plant kind in one file: the mass-spring-damper, checked against its
//! closed-form motion and its energy balance, and hosted by the same [`System`] as the paper's
//! mass-damper — as the physical system and as the estimator's robot model, concrete or chosen
//! at run time ([`PlantKind`] → [`AnyPlant`]).
use easc_core::control::{Pid, PidGains};
use easc_core::energy::EnergyTank;
use easc_core::layers::{LoopLayer, LoopParams, SequenceLayer};
use easc_core::plant::{
    AnyPlant, FreeSpace, MassDamper, MassDamperParams, MassSpringDamper, MassSpringDamperParams,
    PhysicalSystem, PlantKind,
};
use easc_core::sequence::{
    Adaptation, BudgetSource, EnergyEstimator, Estimator, SequenceController, Trajectory,
};
use easc_core::{Force, Position, System, TickRecord};

/// `y(t)` and `v(t)` of `m y'' + b y' + k y = 0` from `(y0, v0)`, in closed form (the three
/// damping cases, and `k = 0`).
fn free(m: f64, b: f64, k: f64, y0: f64, v0: f64, t: f64) -> (f64, f64) {
    let a = b / (2.0 * m);
    let w2 = k / m;
    if k == 0.0 {
        // m v' = −b v
        let c = 2.0 * a;
        return if c == 0.0 {
            (y0 + v0 * t, v0)
        } else {
            (y0 + v0 * (1.0 - (-c * t).exp()) / c, v0 * (-c * t).exp())
        };
    }
    let d = a * a - w2;
    if d < 0.0 {
        let wd = (-d).sqrt();
        let (s, c) = (wd * t).sin_cos();
        let e = (-a * t).exp();
        let bb = (v0 + a * y0) / wd;
        (
            e * (y0 * c + bb * s),
            e * (-a * (y0 * c + bb * s) + (-y0 * wd * s + bb * wd * c)),
        )
    } else if d == 0.0 {
        let e = (-a * t).exp();
        let c1 = v0 + a * y0;
        (e * (y0 + c1 * t), e * (c1 - a * (y0 + c1 * t)))
    } else {
        let be = d.sqrt();
        let (r1, r2) = (-a + be, -a - be);
        let c1 = (v0 - r2 * y0) / (r1 - r2);
        let c2 = y0 - c1;
        (
            c1 * (r1 * t).exp() + c2 * (r2 * t).exp(),
            c1 * r1 * (r1 * t).exp() + c2 * r2 * (r2 * t).exp(),
        )
    }
}

/// Motion over one interval with a held force: the free motion about the shifted equilibrium.
/// `(m, b, k)` the body, `(x0, v0)` its state at the start.
fn forced(
    (m, b, k): (f64, f64, f64),
    rest: f64,
    f: f64,
    (x0, v0): (f64, f64),
    t: f64,
) -> (f64, f64) {
    let eq = rest + f / k;
    let (y, v) = free(m, b, k, x0 - eq, v0, t);
    (eq + y, v)
}

#[test]
fn free_response_matches_the_closed_form() {
    let t = 1e-3;
    // under-, critically and over-damped, undamped, and no spring at all
    let crit = 2.0 * (50.0f64 * 2.0).sqrt();
    for &(m, b, k) in &[
        (2.0, 0.4, 50.0),
        (2.0, crit, 50.0),
        (2.0, 40.0, 50.0),
        (0.5, 0.0, 2000.0),
        (1.5, 3.0, 0.0),
    ] {
        let mut p = MassSpringDamperParams::new([m], [b], [k]);
        p.rest_position = [0.25];
        p.position = [0.75];
        p.velocity = [-1.0];
        let mut msd = MassSpringDamper::new("plant", p, t).unwrap();
        for _ in 0..2000 {
            msd.advance(&Force([0.0]), &[0.0]);
        }
        let (y, v) = free(m, b, k, 0.5, -1.0, 2.0);
        let x = msd.position().0[0];
        let scale = 1.0 + y.abs();
        assert!(
            (x - 0.25 - y).abs() < 1e-11 * scale,
            "{m} {b} {k}: {x} vs {}",
            0.25 + y
        );
        assert!(
            (msd.velocity().0[0] - v).abs() < 1e-10 * (1.0 + v.abs()),
            "{m} {b} {k}"
        );
        let e_spring = 0.5 * k * (x - 0.25).powi(2);
        assert!((msd.potential_energy() - e_spring).abs() < 1e-12 * (1.0 + e_spring));
    }
    // a held force moves the equilibrium to rest + F/k
    let p = MassSpringDamperParams::new([1.0], [2.0], [100.0]);
    let mut msd = MassSpringDamper::new("plant", p, t).unwrap();
    for _ in 0..1000 {
        msd.advance(&Force([3.0]), &[-1.0]);
    }
    let (x, v) = forced((1.0, 2.0, 100.0), 0.0, 2.0, (0.0, 0.0), 1.0);
    assert!((msd.position().0[0] - x).abs() < 1e-12);
    assert!((msd.velocity().0[0] - v).abs() < 1e-11);
    // without a spring it is the mass-damper, to rounding
    let mut md = MassDamper::new("plant", MassDamperParams::new([1.0], [2.0]), t).unwrap();
    let mut ms =
        MassSpringDamper::new("plant", MassSpringDamperParams::new([1.0], [2.0], [0.0]), t)
            .unwrap();
    for k in 0..1000 {
        let f = Force([(k as f64 * 0.01).cos()]);
        md.advance(&f, &[0.0]);
        ms.advance(&f, &[0.0]);
    }
    assert!((md.position().0[0] - ms.position().0[0]).abs() < 1e-13);
}

#[test]
fn stiffness_too_high_for_the_period_is_refused_and_named() {
    // sqrt(k/m)*T = sqrt(1e9/1e-3)*1e-2 = 1e4 rad > 1000
    let p = MassSpringDamperParams::new([1.0, 1e-3], [0.0; 2], [1.0, 1e9]);
    let e = MassSpringDamper::new("model", p, 1e-2).unwrap_err();
    assert!(e.to_string().contains("model.stiffness[1]"), "{e}");
    // the top of the table's range is fine at a period that resolves it (ωT = 31.6)
    let p = MassSpringDamperParams::new([1.0], [0.0], [1e9]);
    let mut msd = MassSpringDamper::new("plant", p, 1e-3).unwrap();
    let mut q = p;
    q.position = [1e-3];
    let mut msd2 = MassSpringDamper::new("plant", q, 1e-3).unwrap();
    for _ in 0..1000 {
        msd.advance(&Force([0.0]), &[0.0]);
        msd2.advance(&Force([0.0]), &[0.0]);
    }
    // undamped: the energy is kept to the accuracy of the exponential
    assert_eq!(msd.potential_energy(), 0.0);
    let e0 = 0.5 * 1e9 * 1e-6;
    let e = msd2.potential_energy() + msd2.kinetic_energy();
    assert!((e - e0).abs() < 1e-9 * e0, "{e} vs {e0}");
}

type SpringSystem<P, R> = System<1, Pid<1>, P, FreeSpace, EnergyEstimator<1, Pid<1>, R, FreeSpace>>;

const T: f64 = 1e-3;

fn gains() -> PidGains<1> {
    PidGains::uniform(400.0, 1000.0, 40.0)
}

/// The paper's plan and PID, on a plant `plant` with the robot model `model` in the estimator.
fn system<P, R>(plant: P, model: R) -> SpringSystem<P, R>
where
    P: PhysicalSystem<1, Port = easc_core::ForcePosition>,
    R: PhysicalSystem<1, Port = easc_core::ForcePosition> + Sync,
{
    let pid = |n| Pid::new(n, gains(), T).unwrap();
    let estimator = EnergyEstimator::from_models(pid("lc_model"), model, FreeSpace);
    let trajectory = Trajectory::line([0.0], [1.0], 1.0).unwrap();
    let easc = SequenceController::new(
        trajectory,
        estimator,
        BudgetSource::Lockstep,
        Adaptation::None,
        T,
    )
    .unwrap();
    let lc = LoopLayer::new(
        pid("controller"),
        LoopParams::new(T, [2.0]),
        plant.feedback(),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap();
    let sequence = SequenceLayer::new(easc, 1, Position([0.0]), 0.0).unwrap();
    System::from_layers(sequence, lc, plant, FreeSpace, 3001, 0.01).unwrap()
}

fn spring(k: f64) -> MassSpringDamper<1> {
    let mut p = MassSpringDamperParams::new([2.0], [1.0], [k]);
    p.rest_position = [0.0];
    MassSpringDamper::new("plant", p, T).unwrap()
}

/// ∫₀ᵀ b v(t)² dt over one interval, by Simpson's rule (64 panels) on the closed-form motion.
fn dissipation(r: &TickRecord<1>, m: f64, b: f64, k: f64) -> f64 {
    let n = 64;
    let h = T / n as f64;
    let v = |s: f64| forced((m, b, k), 0.0, r.f[0], (r.x[0], r.v[0]), s).1;
    let mut acc = v(0.0).powi(2) + v(T).powi(2);
    for i in 1..n {
        acc += if i % 2 == 1 { 4.0 } else { 2.0 } * v(i as f64 * h).powi(2);
    }
    b * acc * h / 3.0
}

#[test]
fn energy_balance_of_a_closed_loop_run() {
    let k = 30.0;
    let mut sys = system(spring(k), spring(k));
    let trace = sys.run().unwrap();
    let exchanged: f64 = trace[1..].iter().map(|r| r.dh_ex).sum();
    let dissipated: f64 = trace[..trace.len() - 1]
        .iter()
        .map(|r| dissipation(r, 2.0, 1.0, k))
        .sum();
    // the state the last sampled interval ended in: the last record's, before its advance
    let last = trace.last().unwrap();
    let stored = 0.5 * 2.0 * last.v[0].powi(2) + 0.5 * k * last.x[0].powi(2);
    let plant = sys.physical_system();
    let balance = exchanged - stored - dissipated;
    assert!(
        balance.abs() < 1e-9,
        "in {exchanged}, stored {stored}, dissipated {dissipated}: {balance}"
    );
    // the PID holds the cart at the goal against the spring: ½ k (1 m)² stored there
    assert!(
        (plant.potential_energy() - 0.5 * k).abs() < 0.02 * k,
        "{}",
        plant.potential_energy()
    );
    assert!(dissipated > 0.5);
}

#[test]
fn spring_plant_and_model_in_one_system() {
    // model = reality: the tank stays at zero in the window
    let mut ideal = system(spring(30.0), spring(30.0));
    let trace = ideal.run().unwrap();
    let s = ideal.summarize(&trace);
    assert!(
        s.e_tank_min_window.abs() < 1e-9 && s.e_tank_max_window.abs() < 1e-9,
        "{s:?}"
    );
    // the plan is paid for: the spring's ½ k x² at the goal is in the budget
    assert!(s.budget_sent > 0.5 * 30.0, "{s:?}");
    assert!(s.goal_reached.is_some(), "{s:?}");
    // a stiffer real spring than modelled needs more energy than budgeted: the tank goes
    // negative by about the extra ½ Δk x² at the goal
    let mut stiff = system(spring(60.0), spring(30.0));
    let trace = stiff.run().unwrap();
    let s2 = stiff.summarize(&trace);
    assert!(s2.e_tank_end_window < -10.0, "{s2:?}");
    assert!((s2.budget_sent - s.budget_sent).abs() < 1e-9);
}

#[test]
fn plant_kind_chosen_at_run_time_runs_the_same() {
    let p = MassSpringDamperParams::new([2.0], [1.0], [30.0]);
    let kind = PlantKind::MassSpringDamper(p);
    let any: AnyPlant<1> = kind.build("plant", T).unwrap();
    let model: AnyPlant<1> = kind.build("model", T).unwrap();
    let mut a = system(any, model);
    let mut c = system(spring(30.0), spring(30.0));
    let (ta, tc) = (a.run().unwrap(), c.run().unwrap());
    assert_eq!(ta, tc);
    // the estimator's preview over the same model is the same too
    let traj = Trajectory::line([0.0], [1.0], 1.0).unwrap();
    let pid = Pid::new("m", gains(), T).unwrap();
    let pa = EnergyEstimator::from_models(pid, model, FreeSpace).preview(&traj, T, 1000);
    let pc = EnergyEstimator::from_models(pid, spring(30.0), FreeSpace).preview(&traj, T, 1000);
    assert_eq!(pa.quanta, pc.quanta);
}
