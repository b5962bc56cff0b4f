//! The C ABI driven from Rust as a C host drives it (raw pointers, status codes): the layers
//! behind it are the core's, tick for tick; bad input gives an error code and a message naming
//! what and where, and changes nothing.

use easc_capi::*;
use easc_core::{with_dimension, PaperScenario, ScenarioConfig, System, TickRecord};
use std::ffi::{CStr, CString};
use std::ptr;

fn last_error() -> String {
    unsafe { CStr::from_ptr(easc_last_error()) }
        .to_str()
        .unwrap()
        .to_string()
}

fn paper(name: &str) -> *mut EascModel {
    let name = CString::new(name).unwrap();
    let mut m = ptr::null_mut();
    assert_eq!(
        unsafe { easc_model_paper(name.as_ptr(), &mut m) },
        EascStatus::Ok
    );
    assert!(!m.is_null());
    m
}

fn load(path: &str) -> Result<*mut EascModel, (EascStatus, String)> {
    let p = CString::new(path).unwrap();
    let mut m = ptr::null_mut();
    match unsafe { easc_model_load(p.as_ptr(), &mut m) } {
        EascStatus::Ok => Ok(m),
        s => {
            assert!(m.is_null());
            Err((s, last_error()))
        }
    }
}

fn examples(name: &str) -> String {
    format!("{}/../../examples/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn info(m: *const EascModel) -> EascModelInfo {
    let mut i = std::mem::MaybeUninit::uninit();
    assert_eq!(
        unsafe { easc_model_info(m, i.as_mut_ptr()) },
        EascStatus::Ok
    );
    unsafe { i.assume_init() }
}

fn layers(m: *const EascModel) -> (*mut EascLoop, *mut EascSequence) {
    let (mut lc, mut seq) = (ptr::null_mut(), ptr::null_mut());
    unsafe {
        assert_eq!(easc_loop_new(m, ptr::null(), 0, &mut lc), EascStatus::Ok);
        assert_eq!(
            easc_sequence_new(m, ptr::null(), 0, &mut seq),
            EascStatus::Ok
        );
    }
    (lc, seq)
}

fn zero_down() -> EascDown {
    unsafe { std::mem::zeroed() }
}

fn zero_up() -> EascUp {
    unsafe { std::mem::zeroed() }
}

fn loop_state(lc: *mut EascLoop) -> EascLoopState {
    let mut s = std::mem::MaybeUninit::uninit();
    assert_eq!(
        unsafe { easc_loop_state(lc, s.as_mut_ptr()) },
        EascStatus::Ok
    );
    unsafe { s.assume_init() }
}

/// The host's tick order (as `System::step`): feedback, the sequence layer (a burst every
/// `divider` ticks, one message offered per tick), the loop layer, the plant, the up message
/// back to the sequence layer.
struct Host {
    lc: *mut EascLoop,
    seq: *mut EascSequence,
    burst: Vec<EascDown>,
    slot: usize,
    k: u64,
    up: EascUp,
}

impl Host {
    fn new(m: *const EascModel) -> Self {
        let (lc, seq) = layers(m);
        let d = info(m).divider as usize;
        Self {
            lc,
            seq,
            burst: vec![zero_down(); d],
            slot: 0,
            k: 0,
            up: zero_up(),
        }
    }

    /// One tick with the measured position `x`; the force to hold.
    fn tick(&mut self, x: &[f64]) -> Result<&EascUp, EascStatus> {
        unsafe {
            if self.slot == 0 {
                let s = easc_sequence_burst(self.seq, self.burst.as_mut_ptr(), self.burst.len());
                assert_eq!(s, EascStatus::Ok);
            }
            let s = easc_loop_offer(self.lc, &self.burst[self.slot], self.k);
            assert_eq!(s, EascStatus::Ok, "{}", last_error());
            match easc_loop_tick(self.lc, self.k, x.as_ptr(), x.len(), &mut self.up) {
                EascStatus::Ok => {}
                s => return Err(s),
            }
            assert_eq!(easc_sequence_feedback(self.seq, &self.up), EascStatus::Ok);
        }
        self.slot = (self.slot + 1) % self.burst.len();
        self.k += 1;
        Ok(&self.up)
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        unsafe {
            easc_loop_free(self.lc);
            easc_sequence_free(self.seq);
        }
    }
}

/// Through the ABI with the core's own mass-damper as the plant, every tick equals
/// `System::step` of the same configuration, bit for bit (the ABI hosts the core's layers; it
/// computes nothing of its own).
fn same_as_system<const N: usize>(cfg: &ScenarioConfig<N>, m: *const EascModel) -> EascUp {
    let mut sys = System::new(cfg).unwrap();
    let mut plant = <easc_core::stack::PaperStack as easc_core::stack::Stack<N>>::plant(
        cfg,
        cfg.rates.loop_period,
    )
    .unwrap();
    let mut host = Host::new(m);
    let mut rec = TickRecord::default();
    let (mut down, mut core) = (Default::default(), easc_core::layers::Up::default());
    let n = info(m).total_ticks;
    assert_eq!(n, sys.total_ticks());
    for k in 0..n {
        sys.step_messages(&mut rec, &mut down, &mut core).unwrap();
        let up = *host.tick(&plant.position().0).unwrap();
        assert_eq!(up.tick, k);
        assert_eq!(
            up.e_tank.to_bits(),
            rec.e_tank.to_bits(),
            "E_tank at tick {k}"
        );
        assert_eq!(up.dh_ex.to_bits(), rec.dh_ex.to_bits(), "dH_ex at tick {k}");
        assert_eq!(
            up.dh_budget.to_bits(),
            rec.dh_budget.to_bits(),
            "budget at {k}"
        );
        assert_eq!(up.e_kin.to_bits(), rec.e_kin.to_bits(), "E_kin at tick {k}");
        // what the passivity limiter withheld unpaid (0 without it), as the core's up has it
        assert_eq!(
            up.unpaid.to_bits(),
            (core.e_tank - core.e_balance).to_bits(),
            "unpaid at tick {k}"
        );
        let mut f = [0.0; N];
        f.copy_from_slice(&up.steering[..N]);
        assert_eq!(f, rec.f, "force at tick {k}");
        assert!(up.steering[N..].iter().all(|&v| v == 0.0));
        plant.step(&easc_core::Force(f)).unwrap();
    }
    let st = loop_state(host.lc);
    assert_eq!(st.ticks, n);
    assert_eq!(
        st.tripped, 0,
        "the watchdog never trips while every tick is served"
    );
    let level = easc_attojoules_to_joules(st.tank_level_aj);
    assert_eq!(level.to_bits(), rec.e_tank.to_bits());
    let credited = i128::from(st.tank_credited_aj);
    let debited = i128::from(st.tank_debited_aj);
    assert_eq!(credited - debited, i128::from(st.tank_level_aj));
    assert_eq!(
        i128::from(st.unpaid_aj),
        sys.loop_layer().counters().unpaid_aj
    );
    host.up
}

#[test]
fn the_paper_scenarios_through_the_abi_equal_the_system_tick_for_tick() {
    for which in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        let m = paper(which.name());
        same_as_system(&ScenarioConfig::paper(which), m);
        unsafe { easc_model_free(m) };
    }
}

#[test]
fn model_files_of_any_dof_and_rate_through_the_abi_equal_the_system() {
    // (the adapted scenario's time scaling feeds back the robot's position: bursts of 5 then
    // differ from single rate, and the ABI must still equal the System bit for bit)
    for file in [
        "paper-ideal.yaml",
        "paper-adapted.yaml",
        "point-mass-7dof.yaml",
        "paper-friction-passivity.yaml",
    ] {
        let path = examples(file);
        let model = easc_model::load_path(std::path::Path::new(&path)).unwrap();
        let m = load(&path).unwrap();
        assert_eq!(info(m).dof as usize, model.scenario.dimension());
        let last = easc_core::with_scenario!(&model.scenario, c => same_as_system(c, m));
        // the limiter's unpaid energy comes through the ABI (tens of joules in the friction
        // fault), and nothing without the limiter
        let limited = file.contains("passivity");
        assert_eq!(last.unpaid > 10.0, limited, "{file}: {}", last.unpaid);
        assert_eq!(last.unpaid == 0.0, !limited, "{file}: {}", last.unpaid);
        // the same model with the sequence layer at 5 loop periods (bursts of 5)
        let src = std::fs::read_to_string(&path)
            .unwrap()
            .replace("sequence: 1 ms", "sequence: 5 ms");
        let model = easc_model::load_str(&src, file).unwrap();
        let (s, name) = (CString::new(src).unwrap(), CString::new(file).unwrap());
        let mut m5 = ptr::null_mut();
        assert_eq!(
            unsafe { easc_model_from_str(s.as_ptr(), name.as_ptr(), &mut m5) },
            EascStatus::Ok
        );
        assert_eq!(info(m5).divider, 5);
        easc_core::with_scenario!(&model.scenario, c => same_as_system(c, m5));
        unsafe {
            easc_model_free(m);
            easc_model_free(m5);
        }
    }
}

#[test]
fn model_info_gives_the_configuration() {
    let m = paper("ideal");
    let i = info(m);
    assert_eq!((i.dof, i.divider, i.total_ticks), (1, 1, 3001));
    assert_eq!(
        (i.loop_period, i.sequence_period, i.duration),
        (1e-3, 1e-3, 3.0)
    );
    assert_eq!((i.plant_mass[0], i.plant_damping[0]), (1.0, 1.0));
    assert_eq!(i.plant_mass[1..], [0.0; EASC_MAX_DOF - 1]);
    // default watchdog 50 ms at 1 ms; brake
    assert_eq!(i.watchdog_ticks, 50);
    assert_eq!(i.safe_behaviour, EascSafeBehaviour::Brake as u32);
    assert_eq!(i.plant_integrator, 0);
    unsafe { easc_model_free(m) };
    // a runtime: section is the loop layer's policy
    let m = load(&examples("planar-2dof-wall.yaml")).unwrap();
    let model =
        easc_model::load_path(std::path::Path::new(&examples("planar-2dof-wall.yaml"))).unwrap();
    let p = easc_model::runtime_policy(&model);
    let i = info(m);
    assert_eq!(i.dof, 2);
    assert_eq!(
        i.watchdog_ticks,
        (p.watchdog_s / 1e-3).round() as u64,
        "{p:?}"
    );
    assert_eq!(
        i.safe_behaviour,
        match p.safe_behaviour {
            easc_core::policy::SafeBehaviour::Brake => 0,
            easc_core::policy::SafeBehaviour::HoldPosition => 1,
        }
    );
    unsafe { easc_model_free(m) };
}

#[test]
fn a_bad_feedback_is_refused_and_changes_nothing() {
    let m = paper("ideal");
    let mut a = Host::new(m);
    let mut b = Host::new(m);
    for _ in 0..100 {
        a.tick(&[0.0]).unwrap();
        b.tick(&[0.0]).unwrap();
    }
    let before = loop_state(a.lc);
    let up_before = a.up;
    let cases: [(&[f64], EascStatus, &str); 5] = [
        (&[f64::NAN], EascStatus::InvalidSignal, "non-finite"),
        (&[f64::INFINITY], EascStatus::InvalidSignal, "non-finite"),
        (&[2e6], EascStatus::InvalidSignal, "out of range"),
        (
            &[0.0, 0.0],
            EascStatus::WrongDof,
            "`feedback` has 2 degrees of freedom, the handle has 1",
        ),
        (
            &[],
            EascStatus::WrongDof,
            "`feedback` has 0 degrees of freedom",
        ),
    ];
    for (x, status, msg) in cases {
        let mut up = a.up;
        let s = unsafe { easc_loop_tick(a.lc, a.k, x.as_ptr(), x.len(), &mut up) };
        assert_eq!(s, status, "{x:?}");
        let e = last_error();
        assert!(e.starts_with("easc_loop_tick: ") && e.contains(msg), "{e}");
        if status == EascStatus::InvalidSignal {
            assert!(e.contains("degree of freedom 0"), "{e}");
        }
        assert_eq!(up, a.up, "the up message is not written");
        assert_eq!(loop_state(a.lc), before, "{x:?} changed the loop layer");
    }
    assert_eq!(a.up, up_before);
    // the refused ticks left no trace: both hosts go on identically
    for _ in 0..50 {
        let ua = *a.tick(&[0.0]).unwrap();
        let ub = *b.tick(&[0.0]).unwrap();
        assert_eq!(ua, ub);
    }
    // a success clears the last error
    assert_eq!(last_error(), "");
    unsafe { easc_model_free(m) };
}

#[test]
fn null_pointers_are_refused_by_name() {
    let m = paper("ideal");
    let (lc, seq) = layers(m);
    let x = [0.0];
    let mut up = zero_up();
    let mut d = zero_down();
    unsafe {
        let check = |s: EascStatus, msg: &str| {
            assert_eq!(s, EascStatus::NullPointer, "{msg}");
            assert_eq!(last_error(), msg);
        };
        let null_lc: *mut EascLoop = ptr::null_mut();
        let mut out = ptr::null_mut();
        check(
            easc_loop_tick(null_lc, 0, x.as_ptr(), 1, &mut up),
            "easc_loop_tick: `lc` is NULL",
        );
        check(
            easc_loop_tick(lc, 0, ptr::null(), 1, &mut up),
            "easc_loop_tick: `feedback` is NULL",
        );
        check(
            easc_loop_tick(lc, 0, x.as_ptr(), 1, ptr::null_mut()),
            "easc_loop_tick: `up` is NULL",
        );
        check(
            easc_loop_offer(lc, ptr::null(), 0),
            "easc_loop_offer: `down` is NULL",
        );
        check(
            easc_loop_offer(null_lc, &d, 0),
            "easc_loop_offer: `lc` is NULL",
        );
        check(
            easc_sequence_next(ptr::null_mut(), &mut d),
            "easc_sequence_next: `seq` is NULL",
        );
        check(
            easc_sequence_burst(seq, ptr::null_mut(), 3),
            "easc_sequence_burst: `out` is NULL",
        );
        check(
            easc_sequence_feedback(seq, ptr::null()),
            "easc_sequence_feedback: `up` is NULL",
        );
        check(
            easc_loop_state(lc, ptr::null_mut()),
            "easc_loop_state: `out` is NULL",
        );
        check(
            easc_model_info(ptr::null(), ptr::null_mut()),
            "easc_model_info: `model` is NULL",
        );
        check(
            easc_loop_new(ptr::null(), ptr::null(), 0, &mut out),
            "easc_loop_new: `model` is NULL",
        );
        check(
            easc_loop_new(m, ptr::null(), 0, ptr::null_mut()),
            "easc_loop_new: `out` is NULL",
        );
        check(
            easc_model_load(ptr::null(), &mut ptr::null_mut()),
            "easc_model_load: `path` is NULL",
        );
        assert!(out.is_null());
        // nothing ran: the layers are still at their start
        assert_eq!(loop_state(lc).ticks, 0);
        let mut st = std::mem::zeroed();
        assert_eq!(easc_sequence_state(seq, &mut st), EascStatus::Ok);
        assert_eq!(st.next_tick, 0);
        easc_loop_free(lc);
        easc_sequence_free(seq);
        easc_loop_free(ptr::null_mut());
        easc_sequence_free(ptr::null_mut());
        easc_model_free(ptr::null_mut());
        easc_model_free(m);
    }
}

#[test]
fn messages_of_another_dof_or_with_nan_are_refused_and_change_nothing() {
    let m = paper("ideal");
    let (lc, seq) = layers(m);
    unsafe {
        let mut d = zero_down();
        assert_eq!(easc_sequence_next(seq, &mut d), EascStatus::Ok);
        let before = loop_state(lc);
        let mut bad = d;
        bad.dof = 2;
        assert_eq!(easc_loop_offer(lc, &bad, 0), EascStatus::WrongDof);
        assert_eq!(
            last_error(),
            "easc_loop_offer: `down.dof` has 2 degrees of freedom, the handle has 1"
        );
        let mut bad = d;
        bad.setpoint[0] = f64::NAN;
        assert_eq!(easc_loop_offer(lc, &bad, 0), EascStatus::InvalidSignal);
        let mut bad = d;
        bad.dh_budget = f64::INFINITY;
        bad.budget_aj = easc_joules_to_attojoules(1.0);
        assert_eq!(easc_loop_offer(lc, &bad, 0), EascStatus::InvalidSignal);
        assert!(last_error().contains("dH_budget"), "{}", last_error());
        assert_eq!(
            loop_state(lc),
            before,
            "no budget was booked by a refused message"
        );
        // the up message into the sequence layer
        let mut up = zero_up();
        up.dof = 1;
        assert_eq!(easc_loop_offer(lc, &d, 0), EascStatus::Ok);
        assert_eq!(
            easc_loop_tick(lc, 0, [0.0].as_ptr(), 1, &mut up),
            EascStatus::Ok
        );
        let mut st0 = std::mem::zeroed();
        assert_eq!(easc_sequence_state(seq, &mut st0), EascStatus::Ok);
        // a loop without the passivity limiter reports nothing withheld unpaid
        assert_eq!(up.unpaid, 0.0);
        for field in 0..5 {
            let mut bad = up;
            match field {
                0 => bad.e_tank = f64::NAN,
                1 => bad.position[0] = f64::NEG_INFINITY,
                2 => bad.unpaid = -1e-3,
                3 => bad.unpaid = f64::NAN,
                _ => bad.dof = 13,
            }
            let s = easc_sequence_feedback(seq, &bad);
            assert_ne!(s, EascStatus::Ok);
            let e = last_error();
            assert!(e.starts_with("easc_sequence_feedback: "), "{e}");
            if field == 2 || field == 3 {
                assert_eq!(s, EascStatus::InvalidSignal);
                assert!(e.contains("up.unpaid"), "{e}");
            }
        }
        // a sequence layer fed the refused messages computes what an untouched one computes
        let (_, twin) = layers(m);
        let mut d0 = zero_down();
        assert_eq!(easc_sequence_next(twin, &mut d0), EascStatus::Ok);
        assert_eq!(easc_sequence_feedback(seq, &up), EascStatus::Ok);
        assert_eq!(easc_sequence_feedback(twin, &up), EascStatus::Ok);
        let (mut a, mut b) = (zero_down(), zero_down());
        assert_eq!(easc_sequence_next(seq, &mut a), EascStatus::Ok);
        assert_eq!(easc_sequence_next(twin, &mut b), EascStatus::Ok);
        assert_eq!(a, b);
        easc_sequence_free(twin);
        easc_loop_free(lc);
        easc_sequence_free(seq);
        easc_model_free(m);
    }
}

#[test]
fn enum_arguments_out_of_their_set_are_refused() {
    let m = paper("ideal");
    let (lc, seq) = layers(m);
    unsafe {
        assert_eq!(easc_loop_trip(lc, 0, 3), EascStatus::InvalidParameter);
        assert!(last_error().contains("`cause` = 3"), "{}", last_error());
        assert_eq!(
            easc_loop_set_policy(lc, 10, 2),
            EascStatus::InvalidParameter
        );
        assert!(
            last_error().contains("`safe_behaviour` = 2"),
            "{}",
            last_error()
        );
        assert_eq!(loop_state(lc).tripped, 0);
        // a valid trip latches the safe behaviour; budget offered afterwards is discarded
        assert_eq!(
            easc_loop_trip(lc, 0, EascTripCause::Stall as u32),
            EascStatus::Ok
        );
        let mut d = zero_down();
        assert_eq!(easc_sequence_next(seq, &mut d), EascStatus::Ok);
        d.budget_aj = easc_joules_to_attojoules(0.25);
        d.dh_budget = 0.25;
        assert_eq!(easc_loop_offer(lc, &d, 0), EascStatus::Ok);
        let mut up = zero_up();
        assert_eq!(
            easc_loop_tick(lc, 0, [0.0].as_ptr(), 1, &mut up),
            EascStatus::Ok
        );
        let st = loop_state(lc);
        assert_eq!((st.tripped, st.trip_cause, st.trip_tick), (1, 1, 0));
        assert_eq!(i128::from(st.discarded_aj), 250_000_000_000_000_000);
        assert_eq!(i128::from(st.tank_credited_aj), 0);
        assert_eq!(up.safe, 1);
        easc_loop_free(lc);
        easc_sequence_free(seq);
        easc_model_free(m);
    }
}

#[test]
fn the_watchdog_of_the_model_trips_a_host_that_stops_offering() {
    let m = paper("ideal");
    let mut h = Host::new(m);
    for _ in 0..10 {
        h.tick(&[0.0]).unwrap();
    }
    // no more setpoints: the 50-tick watchdog (default 50 ms at 1 ms) latches the brake
    let mut up = zero_up();
    for k in h.k..h.k + 60 {
        assert_eq!(
            unsafe { easc_loop_tick(h.lc, k, [0.0].as_ptr(), 1, &mut up) },
            EascStatus::Ok
        );
    }
    let st = loop_state(h.lc);
    assert_eq!(
        (st.tripped, st.trip_cause),
        (1, EascTripCause::Watchdog as u32)
    );
    // last delivery at tick 9; silent for more than 50 ticks trips at tick 60
    assert_eq!(st.trip_tick, 9 + 51);
    assert_eq!(up.safe, 1);
    unsafe { easc_model_free(m) };
}

#[test]
fn model_files_that_cannot_be_read_or_do_not_conform_name_the_place() {
    let (s, e) = load("/nonexistent/model.yaml").unwrap_err();
    assert_eq!(s, EascStatus::Io);
    assert!(
        e.starts_with("easc_model_load: cannot read model file `/nonexistent/model.yaml`: "),
        "{e}"
    );
    let dir = std::env::temp_dir().join(format!("easc-capi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.yaml");
    let src = std::fs::read_to_string(examples("paper-ideal.yaml"))
        .unwrap()
        .replace(
            "mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
            "mass: -1 kg, damping: 1 N*s/m }\n\nconnections",
        );
    std::fs::write(&bad, src).unwrap();
    let (s, e) = load(bad.to_str().unwrap()).unwrap_err();
    assert_eq!(s, EascStatus::InvalidModel, "{e}");
    assert!(e.contains("bad.yaml:") && e.contains("error["), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
    // unknown paper name
    let name = CString::new("nope").unwrap();
    let mut m = ptr::null_mut();
    assert_eq!(
        unsafe { easc_model_paper(name.as_ptr(), &mut m) },
        EascStatus::InvalidParameter
    );
    assert!(
        last_error().contains("ideal, friction, adapted"),
        "{}",
        last_error()
    );
    assert!(m.is_null());
}

#[test]
fn a_measured_initial_position_of_another_dof_is_refused() {
    let m = paper("ideal");
    let mut lc = ptr::null_mut();
    let x = [0.1, 0.2];
    unsafe {
        assert_eq!(
            easc_loop_new(m, x.as_ptr(), 2, &mut lc),
            EascStatus::WrongDof
        );
        assert!(lc.is_null());
        let nan = [f64::NAN];
        assert_eq!(
            easc_loop_new(m, nan.as_ptr(), 1, &mut lc),
            EascStatus::InvalidSignal
        );
        assert!(
            last_error().contains("initial_position"),
            "{}",
            last_error()
        );
        // a measured start: the first tick's ΔH_ex is relative to it
        assert_eq!(
            easc_loop_new(m, [0.25].as_ptr(), 1, &mut lc),
            EascStatus::Ok
        );
        let mut up = zero_up();
        assert_eq!(
            easc_loop_tick(lc, 0, [0.25].as_ptr(), 1, &mut up),
            EascStatus::Ok
        );
        assert_eq!((up.dh_ex, up.position[0]), (0.0, 0.25));
        easc_loop_free(lc);
        easc_model_free(m);
    }
}

#[test]
fn status_names_and_limits() {
    let name = |s: u32| {
        unsafe { CStr::from_ptr(easc_status_name(s)) }
            .to_str()
            .unwrap()
    };
    assert_eq!(name(EascStatus::Ok as u32), "ok");
    assert_eq!(name(EascStatus::WrongDof as u32), "wrong_dof");
    assert_eq!(name(EascStatus::Poisoned as u32), "poisoned");
    assert_eq!(name(99), "unknown");
    for s in 0..10u32 {
        assert_ne!(name(s), "unknown");
    }
    assert_eq!(easc_max_dof() as usize, easc_core::MAX_DIMENSION);
    for n in 0..=20u32 {
        let ok = with_dimension!(n as usize, N => N > 0, _ => false);
        assert_eq!(easc_dof_supported(n), ok, "{n}");
    }
}

#[test]
fn check_feedback_refuses_what_the_tick_refuses_and_changes_nothing() {
    let m = paper("ideal");
    let mut h = Host::new(m);
    h.tick(&[0.0]).unwrap();
    let before = loop_state(h.lc);
    unsafe {
        let ok = [0.001];
        assert_eq!(
            easc_loop_check_feedback(h.lc, ok.as_ptr(), 1),
            EascStatus::Ok
        );
        let nan = [f64::NAN];
        assert_eq!(
            easc_loop_check_feedback(h.lc, nan.as_ptr(), 1),
            EascStatus::InvalidSignal
        );
        assert!(last_error().starts_with("easc_loop_check_feedback: non-finite"));
        assert_eq!(
            easc_loop_check_feedback(h.lc, ok.as_ptr(), 3),
            EascStatus::WrongDof
        );
        assert_eq!(
            easc_loop_check_feedback(h.lc, ptr::null(), 1),
            EascStatus::NullPointer
        );
    }
    assert_eq!(loop_state(h.lc), before);
    unsafe { easc_model_free(m) };
}
