//! The sequence layer's reaction to a contact alarm (`layers::Reaction`), on the paper's cart
//! meeting a wall the model lacks (examples/detect-contact.yaml's numbers): with no reaction the
//! PID keeps pressing into the wall; `stop` holds the position reported with the alarm; `back_off`
//! goes back along the plan and leaves the wall. Read back from the records and the layers.
use easc_core::config::Detector;
use easc_core::control::{Pid, PidGains};
use easc_core::energy::EnergyTank;
use easc_core::layers::{LoopLayer, LoopParams, Reaction, SequenceLayer};
use easc_core::plant::{FreeSpace, MassDamper, MassDamperParams, PhysicalSystem, WallContact};
use easc_core::sequence::{
    Adaptation, BudgetSource, EnergyEstimator, SequenceController, Trajectory,
};
use easc_core::{Position, System, TickRecord};

const T: f64 = 1e-3;
const WALL: f64 = 0.6;
const STIFFNESS: f64 = 1e4;

type Cart = System<
    1,
    Pid<1>,
    MassDamper<1>,
    WallContact<1>,
    EnergyEstimator<1, Pid<1>, MassDamper<1>, FreeSpace>,
>;

fn cart(reaction: Reaction) -> Cart {
    let gains = PidGains::uniform(400.0, 1000.0, 40.0);
    let pid = |n| Pid::new(n, gains, T).unwrap();
    let body = || MassDamper::new("plant", MassDamperParams::new([1.0], [1.0]), T).unwrap();
    let estimator = EnergyEstimator::from_models(pid("lc_model"), body(), FreeSpace);
    let easc = SequenceController::new(
        Trajectory::line([0.0], [1.0], 1.0).unwrap(),
        estimator,
        BudgetSource::Lockstep,
        Adaptation::None,
        T,
    )
    .unwrap();
    let sequence = SequenceLayer::new(easc, 1, Position([0.0]), 0.0)
        .unwrap()
        .with_detector(&Detector::default())
        .with_reaction(reaction)
        .unwrap();
    let plant = body();
    let lc = LoopLayer::new(
        pid("controller"),
        LoopParams::new(T, [1.0]),
        plant.feedback(),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap();
    let wall = WallContact::new([WALL], [STIFFNESS], [10.0]).unwrap();
    System::from_layers(sequence, lc, plant, wall, 3001, 0.01).unwrap()
}

struct Run {
    trace: Vec<TickRecord<1>>,
    /// Tick and position of the up message that raised the first contact alarm.
    alarm: Option<(u64, f64)>,
    reacted_at: Option<u64>,
    sys: Cart,
}

fn run(reaction: Reaction) -> Run {
    let mut sys = cart(reaction);
    let mut trace = Vec::new();
    let mut alarm = None;
    let (mut rec, mut down, mut up) = (
        TickRecord::default(),
        Default::default(),
        Default::default(),
    );
    for _ in 0..sys.total_ticks() {
        sys.step_messages(&mut rec, &mut down, &mut up).unwrap();
        trace.push(rec);
        if alarm.is_none()
            && sys
                .sequence_layer()
                .detector()
                .events()
                .first("contact")
                .is_some()
        {
            alarm = Some((up.tick, up.position[0]));
        }
    }
    let reacted_at = sys.sequence_layer().reacted_at();
    Run {
        trace,
        alarm,
        reacted_at,
        sys,
    }
}

#[test]
fn without_a_reaction_the_cart_keeps_pressing_into_the_wall() {
    let r = run(Reaction::None);
    assert!(r.alarm.is_some() && r.reacted_at.is_none());
    let last = r.trace.last().unwrap();
    // the setpoint went on to 1 m; the cart is held at the wall by a large force
    assert_eq!(last.sp[0], 1.0);
    assert!(last.x[0] > WALL && last.f[0] > 100.0, "{:?}", last);
}

#[test]
fn stop_holds_the_reported_position_with_no_budget() {
    let r = run(Reaction::Stop);
    let (tick, at) = r.alarm.unwrap();
    // the alarm is raised from the tank, after the cart reaches the wall
    let first = r.trace.iter().position(|t| t.x[0] > WALL).unwrap() as u64;
    assert!(
        tick >= first && tick - first <= 50,
        "wall at {first}, alarm at {tick}"
    );
    assert_eq!(r.reacted_at, Some(tick + 1));
    for t in &r.trace[tick as usize + 1..] {
        assert_eq!(t.sp, [at]);
        assert_eq!(t.dh_budget, 0.0);
        assert!(!t.in_window);
    }
    assert!(r.sys.sequence_layer().plan_done());
    // held at the alarm's position: the wall's spring is all the force left (the PID's integral
    // of the pressing holds a little of it), far below pressing on
    let last = r.trace.last().unwrap();
    let pressing = run(Reaction::None).trace.last().unwrap().f[0];
    assert!(
        last.f[0].abs() < 0.5 * pressing,
        "{} vs {pressing}",
        last.f[0]
    );
}

#[test]
fn back_off_returns_along_the_plan_and_leaves_the_wall() {
    let time = 0.2;
    let r = run(Reaction::BackOff { time });
    let (tick, at) = r.alarm.unwrap();
    let start = tick as usize + 1;
    assert_eq!(r.reacted_at, Some(start as u64));
    // the first reaction setpoint is the reported position; after `time` the plan's setpoint
    // `time` of plan time before the alarm (the plan is 1 m/s from 0: sp = τ)
    let tau = tick as f64 * T; // the plan time of the alarm tick's setpoint
    assert!((r.trace[start].sp[0] - at).abs() < 1e-12);
    let n = (time / T).round() as usize;
    let target = tau - time;
    for t in &r.trace[start + n..] {
        assert!((t.sp[0] - target).abs() < 1e-12, "{} vs {target}", t.sp[0]);
    }
    // monotonic in between (minimum jerk from `at` down to the target)
    assert!(r.trace[start..=start + n]
        .windows(2)
        .all(|w| w[1].sp[0] <= w[0].sp[0]));
    // off the wall at the end
    assert!(r.trace.last().unwrap().x[0] < WALL);
}
