//! The velocity/momentum stack (paper eq. 2) plugged into the generic layers: a velocity-source
//! robot ([`VelocitySource`]) steered by a velocity law ([`VelocityLaw`]), as the physical system
//! and as the estimator's robot model, hosted by the same [`System`] as the paper's use case.
use easc_core::control::{ControlLaw, PidGains, VelocityLaw};
use easc_core::energy::EnergyTank;
use easc_core::layers::{Down, LoopLayer, LoopParams, SequenceLayer, TripCause, Up};
use easc_core::plant::{FreeSpace, PhysicalSystem, VelocitySource, VelocitySourceParams};
use easc_core::policy::SafeBehaviour;
use easc_core::sequence::{
    Adaptation, BudgetSource, EnergyEstimator, SequenceController, Trajectory,
};
use easc_core::{Momentum, Position, System, TickRecord, Velocity};

const T: f64 = 1e-3;
const M: f64 = 1.0;

fn gains<const N: usize>() -> PidGains<N> {
    // a virtual spring of 400 N/m driving a virtual damper of 20 N*s/m: 20 rad/s of bandwidth
    PidGains::uniform(400.0, 0.0, 20.0)
}

type VmSystem<const N: usize> = System<
    N,
    VelocityLaw<N>,
    VelocitySource<N>,
    FreeSpace,
    EnergyEstimator<N, VelocityLaw<N>, VelocitySource<N>, FreeSpace>,
>;

/// A plan from the origin to `goal` in 1 s (3 s run, T = 1 ms) on velocity sources of `mass`:
/// model friction 1 N*s/m, real friction `real_b`.
fn system_n<const N: usize>(mass: [f64; N], real_b: f64, goal: [f64; N]) -> VmSystem<N> {
    let x0 = Position([0.0; N]);
    let law = |name| VelocityLaw::new(name, gains(), T, x0).unwrap();
    let source = |name, b| VelocitySource::new(name, VelocitySourceParams::new(mass, [b; N]), T);
    let plant = source("plant", real_b).unwrap();
    let estimator =
        EnergyEstimator::from_models(law("lc_model"), source("model", 1.0).unwrap(), FreeSpace);
    let trajectory = Trajectory::line([0.0; N], goal, 1.0).unwrap();
    let easc = SequenceController::new(
        trajectory,
        estimator,
        BudgetSource::Lockstep,
        Adaptation::None,
        T,
    )
    .unwrap();
    let tank = EnergyTank::new(0.0).unwrap();
    let lc = LoopLayer::new(
        law("controller"),
        LoopParams::new(T, mass),
        plant.feedback(),
        tank,
    )
    .unwrap();
    let sequence = SequenceLayer::new(easc, 1, x0, 0.0).unwrap();
    System::from_layers(sequence, lc, plant, FreeSpace, 3001, 0.01).unwrap()
}

/// The paper's plan (1 m in 1 s) on a velocity source of 1 kg.
fn system(real_b: f64) -> VmSystem<1> {
    system_n([M], real_b, [1.0])
}

/// Σ over the run of the work an ideal velocity source does, in closed form from the velocities
/// it was commanded (the trace's steering column): ΔE_kin + friction b v² T + jump losses
/// ½ m Δv² per interval, for the intervals 0..n−1 (whose exchange the ticks 1..n sample).
fn closed_form_work(trace: &[TickRecord<1>], b: f64) -> (f64, f64, f64) {
    let (mut friction, mut jumps) = (0.0, 0.0);
    let mut v_before = 0.0;
    for r in &trace[..trace.len() - 1] {
        let v = r.f[0];
        friction += b * v * v * T;
        jumps += 0.5 * M * (v - v_before) * (v - v_before);
        v_before = v;
    }
    let ke = 0.5 * M * v_before * v_before;
    (ke, friction, jumps)
}

#[test]
fn energy_balance_of_the_velocity_source() {
    for b in [1.0, 3.0] {
        let mut sys = system(b);
        let trace = sys.run().unwrap();
        let exchanged: f64 = trace.iter().map(|r| r.dh_ex).sum();
        let (ke, friction, jumps) = closed_form_work(&trace, b);
        let balance = exchanged - ke - friction - jumps;
        assert!(
            balance.abs() < 1e-9,
            "b = {b}: in {exchanged}, ΔE_kin {ke}, friction {friction}, jumps {jumps}"
        );
        // the ramp is paid in friction, ≈ b·(1 m/s)²·1 s, and in two velocity steps of the
        // linear profile (0 → 1 m/s at the start, 1 → 0 m/s at the end), ½ m (1 m/s)² each
        assert!((friction - b).abs() < 0.1 * b, "{friction}");
        assert!((jumps - 1.0).abs() < 0.1, "{jumps}");
        // the robot reached the goal and stopped
        let last = trace.last().unwrap();
        assert!((last.x[0] - 1.0).abs() < 1e-3, "{}", last.x[0]);
        assert!(last.v[0].abs() < 1e-3);
    }
}

#[test]
fn ideal_model_keeps_the_tank_at_zero_and_friction_drains_it() {
    let mut ideal = system(1.0);
    let trace = ideal.run().unwrap();
    let s = ideal.summarize(&trace);
    // model = reality: the budget pays exactly what the drive does (Fig. 8)
    assert!(s.e_tank_min_window.abs() < 1e-9, "{s:?}");
    assert!(s.e_tank_max_window.abs() < 1e-9, "{s:?}");
    assert!(s.budget_sent > 0.9, "{s:?}");
    assert!(s.goal_reached.is_some(), "{s:?}");
    // 3x friction: the drive does ≈ 2 J more than the budget over the ramp (Fig. 9)
    // stepped with its messages: the same run as `run`, and the last up message to read
    let mut friction = system(3.0);
    let (mut rec, mut down, mut up) = Default::default();
    let mut trace = Vec::new();
    while friction.ticks() < friction.total_ticks() {
        friction
            .step_messages(&mut rec, &mut down, &mut up)
            .unwrap();
        trace.push(rec);
    }
    assert_eq!(trace, system(3.0).run().unwrap());
    let s3 = friction.summarize(&trace);
    assert!(
        s3.e_tank_end_window < -1.8 && s3.e_tank_end_window > -2.2,
        "{s3:?}"
    );
    assert!(s3.fraction_negative_window > 0.9, "{s3:?}");
    // both runs sent the same budget (lockstep on the same setpoints)
    assert!((s3.budget_sent - s.budget_sent).abs() < 1e-9);
    // the sequence layer saw the velocity law's position and E_pot
    assert!((up.position[0] - 1.0).abs() < 1e-3);
    assert!(up.e_pot < 1e-6);
}

#[test]
fn watchdog_brakes_a_velocity_source_to_zero_velocity() {
    let x0 = Position([0.0]);
    let law = VelocityLaw::new("controller", gains::<1>(), T, x0).unwrap();
    let mut plant = VelocitySource::new("plant", VelocitySourceParams::new([M], [2.0]), T).unwrap();
    let mut params = LoopParams::new(T, [M]);
    params.watchdog_ticks = 5;
    params.safe_behaviour = SafeBehaviour::Brake;
    let mut lc =
        LoopLayer::new(law, params, plant.feedback(), EnergyTank::new(0.0).unwrap()).unwrap();
    let mut up = Up::default();
    let (mut exchanged, mut v_before, mut work) = (0.0, 0.0, 0.0);
    let mut stopped_at = None;
    for k in 0..400u64 {
        // setpoints of a 0.5 m/s ramp until tick 200, then the link goes silent
        if k < 200 {
            let down = Down {
                tick: k,
                setpoint: [0.5 * k as f64 * T],
                budget_aj: 1_000_000_000_000, // 1 µJ per tick
                ..Down::default()
            };
            lc.offer(&down, k).unwrap();
        }
        let v = lc.tick(k, &plant.feedback(), &mut up).unwrap();
        exchanged += up.dh_ex;
        if k < 399 {
            // the same closed form as above, interval by interval
            work += 0.5 * M * (v.0[0] * v.0[0] - v_before * v_before)
                + 0.5 * M * (v.0[0] - v_before) * (v.0[0] - v_before)
                + 2.0 * v.0[0] * v.0[0] * T;
            v_before = v.0[0];
        }
        if lc.is_safe() && stopped_at.is_none() {
            stopped_at = Some((k, PhysicalSystem::position(&plant).0[0], up.position[0]));
        }
        plant.advance(&v, &[0.0]);
    }
    let c = lc.counters();
    // silent from tick 200: the watchdog trips at the first tick more than 5 ticks after the
    // last delivery (199)
    assert_eq!(c.tripped, Some((205, TripCause::Watchdog)));
    let (k, x_trip, x_law) = stopped_at.unwrap();
    assert_eq!(k, 205);
    // brake = zero velocity at once: the robot stands where it was when the layer tripped
    assert_eq!(*lc.held(), Velocity([0.0]));
    assert_eq!(plant.velocity().0, [0.0]);
    let x_end = PhysicalSystem::position(&plant).0[0];
    assert!((x_end - x_trip).abs() < 1e-15, "{x_trip} -> {x_end}");
    // the law's x̂ stays with the robot through the brake
    assert!(
        (up.position[0] - x_end).abs() < 1e-12,
        "{} vs {x_end}",
        up.position[0]
    );
    assert!((x_law - x_trip).abs() < 1e-12);
    // a stopped velocity source exchanges nothing; the sum is the closed form
    assert_eq!(up.dh_ex, 0.0);
    assert!((exchanged - work).abs() < 1e-12, "{exchanged} vs {work}");
    // 200 budgets offered before the silence, all booked (none while safe)
    assert_eq!(lc.tank().credited_attojoules(), 200 * 1_000_000_000_000);
    assert_eq!(c.discarded_aj, 0);
    assert_eq!(c.safe_ticks, 400 - 205);
    // the tank is the ledger of exactly that: credited − exchanged
    assert!((up.e_tank - (200e-6 - exchanged)).abs() < 1e-15);
}

#[test]
fn hold_position_keeps_the_velocity_source_still() {
    let law = VelocityLaw::new("controller", gains(), T, Position([0.2])).unwrap();
    let mut plant = VelocitySource::new(
        "plant",
        VelocitySourceParams {
            position: [0.2],
            ..VelocitySourceParams::new([M], [1.0])
        },
        T,
    )
    .unwrap();
    let mut params = LoopParams::new(T, [M]);
    params.safe_behaviour = SafeBehaviour::HoldPosition;
    let mut lc =
        LoopLayer::new(law, params, plant.feedback(), EnergyTank::new(0.0).unwrap()).unwrap();
    let mut up = Up::default();
    let mut x_trip = f64::NAN;
    for k in 0..1500u64 {
        if k < 100 {
            let down = Down {
                tick: k,
                setpoint: [0.2 + 0.8 * k as f64 * T],
                ..Down::default()
            };
            lc.offer(&down, k).unwrap();
        }
        if k == 100 {
            lc.trip(k, TripCause::DeadlineMiss);
            x_trip = PhysicalSystem::position(&plant).0[0];
        }
        let v = lc.tick(k, &plant.feedback(), &mut up).unwrap();
        plant.advance(&v, &[0.0]);
    }
    // held where it was at the trip (x̂ is exact for a velocity source): the feed-forward's
    // kick at the switch is corrected by the spring, e(k+1) = (1 − T·Kp/Kd)·e(k)
    assert!(x_trip > 0.2 && x_trip < 0.3, "{x_trip}");
    assert_eq!(up.setpoint[0], x_trip);
    let x = PhysicalSystem::position(&plant).0[0];
    assert!((x - x_trip).abs() < 1e-9, "{x} vs {x_trip}");
    assert!(plant.velocity().0[0].abs() < 1e-8);
    assert!((up.position[0] - x).abs() < 1e-12);
    assert_eq!(lc.counters().tripped, Some((100, TripCause::DeadlineMiss)));
}

#[test]
fn momentum_out_of_range_is_refused_without_a_change() {
    let law = VelocityLaw::new("controller", gains(), T, Position([0.0])).unwrap();
    let mut lc = LoopLayer::new(
        law,
        LoopParams::new(T, [M]),
        Momentum([0.0]),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap();
    let before = lc.clone();
    let mut up = Up::default();
    assert!(lc.tick(0, &Momentum([f64::NAN]), &mut up).is_err());
    assert!(lc.tick(0, &Momentum([1e13]), &mut up).is_err());
    assert_eq!(lc, before);
    // the law's E_kin is the held velocity's
    assert_eq!(
        lc.law().kinetic_energy(
            &[2.0],
            &Momentum([0.0]),
            &Momentum([0.0]),
            &Velocity([3.0]),
            1e3
        ),
        9.0
    );
}

#[test]
fn seven_dof_velocity_sources_keep_the_ideal_tank_at_zero() {
    let mass = [1.0, 2.0, 0.5, 4.0, 1.5, 0.25, 3.0];
    let goal = [1.0, -0.5, 0.25, 0.0, 2.0, -1.0, 0.1];
    let mut ideal = system_n(mass, 1.0, goal);
    let trace = ideal.run().unwrap();
    let s = ideal.summarize(&trace);
    assert!(
        s.e_tank_min_window.abs() < 1e-9 && s.e_tank_max_window.abs() < 1e-9,
        "{s:?}"
    );
    // Σ budget over the window = the model's friction ≈ Σ b |Δx_i|²/(1 s) + two velocity
    // steps per DOF (½ m v² each)
    let nominal: f64 = (0..7)
        .map(|i| goal[i] * goal[i] + mass[i] * goal[i] * goal[i])
        .sum();
    assert!(
        (s.budget_sent - nominal).abs() < 0.1 * nominal,
        "{} vs {nominal}",
        s.budget_sent
    );
    let mut rough = system_n(mass, 3.0, goal);
    let trace = rough.run().unwrap();
    assert!(rough.summarize(&trace).e_tank_end_window < -1.0);
}
