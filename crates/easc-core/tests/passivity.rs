//! The loop layer's passivity limiter: `E_tank ≥ floor` at every tick, and the energy delivered
//! to the robot — computed here independently, as `Σ F(k)·(x(k+1) − x(k))` from the plant's own
//! positions — never exceeds the budget booked plus the initial tank (minus the floor), for the
//! friction scenario without adaptation, an aggressive setpoint jump and forged or stale budgets
//! offered straight to `LoopLayer::offer`. And the battery account against closed forms.
use easc_core::config::PaperScenario;
use easc_core::control::{Pid, PidGains, VelocityLaw};
use easc_core::energy::{to_attojoules, BatteryParams, EnergyTank};
use easc_core::layers::{Down, LoopLayer, LoopParams, PassivityParams, Up};
use easc_core::plant::{
    MassDamper, MassDamperParams, PhysicalSystem, VelocitySource, VelocitySourceParams,
};
use easc_core::{Position, ScenarioConfig, System, TickRecord};

const T: f64 = 1e-3;

fn on(floor: f64) -> PassivityParams {
    PassivityParams {
        enabled: true,
        floor,
        ..Default::default()
    }
}

/// Run `cfg` to the end; the records.
fn run(cfg: &ScenarioConfig<1>) -> (Vec<TickRecord<1>>, System<1>) {
    let mut sys = System::new(cfg).unwrap();
    let mut rec = TickRecord::default();
    let mut trace = Vec::new();
    for _ in 0..sys.total_ticks() {
        sys.step(&mut rec).unwrap();
        trace.push(rec);
    }
    (trace, sys)
}

/// Σ F(k)·(x(k+1) − x(k)) over the run: the work of the held force on the plant, from the
/// plant's positions (the trace's `x`), not from the observer.
fn delivered(trace: &[TickRecord<1>]) -> f64 {
    trace
        .windows(2)
        .map(|w| w[0].f[0] * (w[1].x[0] - w[0].x[0]))
        .sum()
}

#[test]
fn friction_three_times_without_adaptation_stays_above_the_floor() {
    let base = ScenarioConfig::paper(PaperScenario::Friction);
    assert_eq!(base.plant.damping()[0], 3.0);
    assert_eq!(base.easc.energy_estimator.robot_model.damping()[0], 1.0);
    // without the limiter the paper's friction run takes the tank well below zero (Fig. 9)
    let (off, _) = run(&base);
    let min_off = off.iter().map(|r| r.e_tank).fold(f64::INFINITY, f64::min);
    assert!(min_off < -0.1, "{min_off}");
    assert!(off.iter().all(|r| !r.limited && r.withheld == 0.0));
    for (initial, floor) in [(0.0, 0.0), (0.5, 0.2), (0.3, -0.1)] {
        let mut cfg = base.clone();
        cfg.loop_controller.energy_tank.initial = initial;
        cfg.loop_controller.passivity = on(floor);
        let (trace, sys) = run(&cfg);
        let tank = sys.loop_layer().tank();
        for r in &trace {
            assert!(r.e_tank >= floor, "t = {}: {} < {floor}", r.t, r.e_tank);
        }
        // exact, in the ledger: Σ debited ≤ initial + Σ credited − floor
        assert!(
            tank.debited_attojoules()
                <= to_attojoules(initial) + tank.credited_attojoules() - to_attojoules(floor)
        );
        let budget: f64 = trace.iter().map(|r| r.dh_budget).sum();
        let work = delivered(&trace);
        assert!(
            work <= budget + initial - floor + 1e-9,
            "{work} > {budget} + {initial}"
        );
        // the limiter acted, and the robot still moved most of the way
        let c = sys.loop_layer().counters();
        assert!(c.limited > 100 && c.withheld > 0.0, "{c:?}");
        assert_eq!(c.limited, trace.iter().filter(|r| r.limited).count() as u64);
        assert!(trace.last().unwrap().x[0] > 0.5);
    }
}

/// A loop layer around a mass–damper (mass, damping, the layer's `kinetic_mass`), offered `down(k)` before tick k; checks the floor at
/// every tick and returns (Σ delivered from the plant's positions, Σ booked budget [J], min
/// tank, ticks limited).
fn drive(
    (mass, damping, kinetic_mass): (f64, f64, f64),
    gains: PidGains<1>,
    initial: f64,
    limit: Option<f64>,
    down: impl Fn(u64) -> Down<1>,
    ticks: u64,
) -> (f64, f64, f64, u64) {
    let mut plant = MassDamper::new("plant", MassDamperParams::new([mass], [damping]), T).unwrap();
    let law = Pid::new("controller", gains, T).unwrap();
    let mut lc = LoopLayer::new(
        law,
        LoopParams::new(T, [kinetic_mass]),
        plant.feedback(),
        EnergyTank::new(initial).unwrap(),
    )
    .unwrap();
    if let Some(floor) = limit {
        lc = lc.with_passivity(&on(floor), [0.0]).unwrap();
    }
    let mut up = Up::default();
    let (mut work, mut booked, mut min) = (0.0, 0.0, f64::INFINITY);
    for k in 0..ticks {
        lc.offer(&down(k), k).unwrap();
        let x0 = plant.position().0[0];
        let f = lc.tick(k, &plant.feedback(), &mut up).unwrap();
        booked += up.dh_budget;
        min = min.min(up.e_tank);
        if let Some(floor) = limit {
            assert!(up.e_tank >= floor, "tick {k}: {} < {floor}", up.e_tank);
        }
        plant.advance(&f, &[0.0]);
        work += f.0[0] * (plant.position().0[0] - x0);
    }
    // the ledger agrees with what the plant took (the last interval is not sampled yet)
    (work, booked, min, lc.counters().limited)
}

#[test]
fn aggressive_setpoint_jump_is_bounded_by_the_tank() {
    // a 1 m step at t = 0 with stiff gains, a 0.05 J tank and 1 mJ of budget over 100 ticks
    let stiff = PidGains::uniform(1e4, 0.0, 50.0);
    let down = |k: u64| {
        Down {
            tick: k,
            setpoint: [1.0],
            ..Down::default()
        }
        .with_budget(if k < 100 { 1e-5 } else { 0.0 })
    };
    let (initial, floor) = (0.05, 0.01);
    let (work, _, min, _) = drive((1.0, 0.0, 1.0), stiff, initial, None, down, 2000);
    assert!(min < -1.0, "the jump needs far more than the tank: {min}");
    assert!(work.is_finite());
    for (mass, damping, kinetic_mass) in [
        (1.0, 0.0, 1.0),
        (1.0, 3.0, 1.0),
        (0.2, 50.0, 0.2),
        (20.0, 0.5, 10.0), // the layer's mass below the robot's: still a bound
        (5.0, 1e3, 5.0),
    ] {
        let (work, booked, min, limited) = drive(
            (mass, damping, kinetic_mass),
            stiff,
            initial,
            Some(floor),
            down,
            2000,
        );
        assert!(min >= floor);
        assert!(limited > 0);
        assert!(
            work <= booked + initial - floor + 1e-12,
            "m = {mass}, b = {damping}: {work} > {booked} + {initial} - {floor}"
        );
        // the floor is reached, not kept far away: at least 90 % of what was there was used
        assert!(
            work >= 0.9 * (booked + initial - floor) - 1e-12 || damping >= 1e3,
            "m = {mass}, b = {damping}: {work}"
        );
    }
}

#[test]
fn forged_and_stale_budgets_cannot_take_the_tank_below_the_floor() {
    // budgets the EaSC never had, offered straight to the loop layer: large negative ones
    // (a forged "energy back" claim), huge positive ones, and the same message twice (stale)
    let gains = PidGains::uniform(400.0, 1000.0, 40.0);
    let mut plant = MassDamper::new("plant", MassDamperParams::new([1.0], [3.0]), T).unwrap();
    let law = Pid::new("controller", gains, T).unwrap();
    let (initial, floor) = (0.2, 0.05);
    let mut lc = LoopLayer::new(
        law,
        LoopParams::new(T, [1.0]),
        plant.feedback(),
        EnergyTank::new(initial).unwrap(),
    )
    .unwrap()
    .with_passivity(&on(floor), [0.0])
    .unwrap();
    let mut up = Up::default();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let (mut offered_aj, mut work, mut booked) = (0i128, 0.0, 0.0);
    for k in 0..5000u64 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
        let budget = match k % 7 {
            0 => -10.0 * u,           // forged claim of energy returned
            3 if k % 700 == 3 => 0.5, // forged gift
            _ => 1e-4 * (u - 0.3),    // noise around zero
        };
        let d = Down {
            tick: k,
            setpoint: [(k as f64 * 7e-4).sin()],
            ..Down::default()
        }
        .with_budget(budget);
        lc.offer(&d, k).unwrap();
        offered_aj += d.budget_aj;
        if k % 5 == 0 {
            // a stale copy of the same message
            lc.offer(&d, k).unwrap();
            offered_aj += d.budget_aj;
        }
        let x0 = plant.position().0[0];
        let f = lc.tick(k, &plant.feedback(), &mut up).unwrap();
        assert!(up.e_tank >= floor, "tick {k}: {}", up.e_tank);
        booked += up.dh_budget;
        plant.advance(&f, &[0.0]);
        work += f.0[0] * (plant.position().0[0] - x0);
    }
    let tank = lc.tank();
    let c = lc.counters();
    // every offered attojoule is booked or refused at the floor, exactly (a refused part of a
    // negative budget is the booked budget less what was offered)
    assert_eq!(tank.credited_attojoules() - c.refused_aj, offered_aj);
    assert!(c.refused_aj > 0);
    // what the robot took up to the last tick (the last interval is not booked yet)
    assert!(tank.debited_attojoules() <= to_attojoules(initial) + tank.credited_attojoules());
    // and the plant's own work, the last interval included (the limiter bounded it too)
    assert!(
        work <= booked + initial - floor + 1e-9,
        "{work} vs {booked} + {initial} - {floor}"
    );
}

/// A loop layer with the limiter (floor `floor`, tank `initial`) steering a velocity source of
/// mass `m` (the layer's `kinetic_mass`) and damping `b` with a PD velocity law.
fn velocity_source_layer(
    m: f64,
    b: f64,
    initial: f64,
    floor: f64,
) -> (LoopLayer<VelocityLaw<1>, 1>, VelocitySource<1>) {
    let gains = PidGains::uniform(400.0, 0.0, 20.0);
    let law = VelocityLaw::new("controller", gains, T, Position([0.0])).unwrap();
    let plant = VelocitySource::new("plant", VelocitySourceParams::new([m], [b]), T).unwrap();
    let lc = LoopLayer::new(
        law,
        LoopParams::new(T, [m]),
        plant.feedback(),
        EnergyTank::new(initial).unwrap(),
    )
    .unwrap()
    .with_passivity(&on(floor), [0.0])
    .unwrap();
    (lc, plant)
}

/// Tick `k` of a 1 m square wave (+1 m, then −1 m from tick 1500) with `budget` [J].
fn square_wave(k: u64, budget: f64) -> Down<1> {
    let sp = if k < 1500 { 1.0 } else { -1.0 };
    Down {
        tick: k,
        setpoint: [sp],
        ..Down::default()
    }
    .with_budget(budget)
}

#[test]
fn velocity_source_stays_above_the_floor() {
    // velocity out / momentum in on a frictionless velocity source: the bound is exact
    let m = 2.0;
    let (initial, floor) = (0.05, 0.0);
    let (mut lc, mut plant) = velocity_source_layer(m, 0.0, initial, floor);
    let mut up = Up::default();
    let mut limited = 0;
    for k in 0..3000u64 {
        lc.offer(&square_wave(k, 0.0), k).unwrap();
        let v = lc.tick(k, &plant.feedback(), &mut up).unwrap();
        assert!(up.e_tank >= floor, "tick {k}: {}", up.e_tank);
        limited += u32::from(lc.last_limited().active);
        plant.advance(&v, &[0.0]);
    }
    assert!(limited > 0);
    // the tank was used: the kinetic energy it paid for came back when braking
    assert!(lc.tank().debited() > 0.0);
}

#[test]
fn damped_velocity_source_stays_above_the_floor() {
    // a velocity source whose friction the layer does not know (it measures it from the
    // impulse the drive gave over each interval): the floor holds at every tick after the
    // first interval (whose friction work `b V(0)² T` no measurement bounds beforehand), and
    // the energy the robot took (Σ ΔH_ex) stays within the budget booked plus the initial
    // tank plus that first interval's work
    for (m, b) in [(1.0, 3.0), (2.0, 0.5), (0.3, 30.0)] {
        let (initial, floor) = (0.05, 0.0);
        let (mut lc, mut plant) = velocity_source_layer(m, b, initial, floor);
        let mut up = Up::default();
        let (mut limited, mut taken, mut booked) = (0, 0.0, 0.0);
        // the first interval's friction work, which no measurement can bound beforehand: the
        // layer knows the friction only once the drive has moved the robot for one interval
        let mut first_friction = 0.0;
        for k in 0..3000u64 {
            // a small budget every tick, less than the friction takes at speed
            lc.offer(&square_wave(k, 1e-5), k).unwrap();
            let v = lc.tick(k, &plant.feedback(), &mut up).unwrap();
            if k == 0 {
                first_friction = b * v.0[0] * v.0[0] * T;
                assert!(first_friction > 0.0);
            }
            let allowed = if k == 1 {
                floor - first_friction
            } else {
                floor
            };
            assert!(
                up.e_tank >= allowed - 1e-15,
                "m {m}, b {b}, tick {k}: {} < {allowed}",
                up.e_tank
            );
            limited += u32::from(lc.last_limited().active);
            taken += up.dh_ex;
            booked += up.dh_budget;
            plant.advance(&v, &[0.0]);
        }
        assert!(limited > 0, "m {m}, b {b}: never limited");
        assert!(
            taken <= booked + initial - floor + first_friction + 1e-12,
            "m {m}, b {b}: {taken} > {booked} + {initial} + {first_friction}"
        );
        // the robot did move: the friction took most of what was there to take
        assert!(
            taken >= 0.5 * (booked + initial - floor),
            "m {m}, b {b}: {taken}"
        );
    }
}

#[test]
fn bad_limiter_and_battery_values_are_refused_with_their_name() {
    let mut cfg = ScenarioConfig::paper(PaperScenario::Friction);
    cfg.loop_controller.passivity = on(0.5); // above the empty tank
    let e = System::new(&cfg).unwrap_err().to_string();
    assert!(e.contains("loop_controller.passivity.floor"), "{e}");
    cfg.loop_controller.passivity = on(f64::NAN);
    let e = System::new(&cfg).unwrap_err().to_string();
    assert!(e.contains("loop_controller.passivity.floor"), "{e}");
    cfg.loop_controller.passivity = on(0.0);
    for (b, what) in [
        ((10.0, 5.0, 1.2), "loop_controller.battery.efficiency"),
        ((10.0, 5.0, 0.0), "loop_controller.battery.efficiency"),
        ((-1.0, 0.0, 0.9), "loop_controller.battery.capacity"),
        ((10.0, 12.0, 0.9), "loop_controller.battery.initial"),
    ] {
        cfg.loop_controller.battery = BatteryParams {
            enabled: true,
            capacity: b.0,
            initial: b.1,
            efficiency: b.2,
        };
        let e = System::new(&cfg).unwrap_err().to_string();
        assert!(e.contains(what), "{e}");
    }
}

#[test]
fn battery_returns_the_braking_energy_times_the_efficiency() {
    // paper §6: in the ideal run ≈ 0.7 J comes back after braking. The account returns the
    // regenerated quanta (ΔH_ex < 0) times η and draws the positive ones.
    let eta = 0.9;
    let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    cfg.loop_controller.battery = BatteryParams {
        enabled: true,
        capacity: 100.0,
        initial: 50.0,
        efficiency: eta,
    };
    let (trace, sys) = run(&cfg);
    let (drawn, regen): (f64, f64) = trace.iter().fold((0.0, 0.0), |(d, g), r| {
        (d + r.dh_ex.max(0.0), g + (-r.dh_ex).max(0.0))
    });
    let s = sys.finish_summary({
        let mut b = sys.summary_builder();
        for r in &trace {
            b.push(r);
        }
        b
    });
    let bt = s.battery.unwrap();
    assert!((bt.drawn - drawn).abs() < 1e-12, "{} vs {drawn}", bt.drawn);
    assert!((bt.returned - eta * regen).abs() < 1e-12);
    assert!((bt.remaining - (50.0 - drawn + eta * regen)).abs() < 1e-12);
    assert_eq!(trace.last().unwrap().battery, bt.remaining);
    // paper §6 (≈ 0.7 J there; 0.48 J here, see the README): what comes back after the window
    // is the robot's kinetic energy at the end of the plan, at most ½ m v_max² = 0.5 J at the
    // plan's 1 m/s, less the friction work while it stops
    let after: f64 = trace
        .iter()
        .filter(|r| !r.in_window)
        .map(|r| (-r.dh_ex).max(0.0))
        .sum();
    let v_max = trace.iter().map(|r| r.v[0].abs()).fold(0.0, f64::max);
    assert!(after <= 0.5 * cfg.plant.mass()[0] * v_max * v_max + 1e-9);
    assert!((0.45..0.52).contains(&after), "{after}");
    assert!((bt.returned - eta * after).abs() < 1e-12, "{}", bt.returned);
    // and the paper's run itself is unchanged by the account
    let (plain, _) = run(&ScenarioConfig::paper(PaperScenario::Ideal));
    assert!(plain
        .iter()
        .zip(&trace)
        .all(|(a, b)| a.e_tank == b.e_tank && a.f == b.f));
    assert!(s.passivity.is_none());
}
