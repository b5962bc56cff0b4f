//! `type:` of a `plant` / `robot_model` (the core's physical-system table): each mistake is one
//! error with its code and the place it is written; every type lowers to its own kind, with
//! its parameters, and runs as its own stack.
use easc_core::plant::{MassSpringDamperParams, PlantKind, VelocitySourceParams};
use easc_core::AnyScenario;
use easc_model::{check_str, load_str, Code};

const SPRING: &str = include_str!("../../../examples/mass-spring-damper.yaml");
const VM: &str = include_str!("../../../examples/velocity-source.yaml");
const VM_DEFAULT: &str = include_str!("good/velocity-momentum.yaml");

/// `src` with `from` (which must occur once) replaced, and the 1-based line and column where the
/// replacement starts.
fn edit(src: &str, from: &str, to: &str) -> (String, u32, u32) {
    assert_eq!(src.matches(from).count(), 1, "`{from}` must occur once");
    let at = src.find(from).unwrap();
    let line = src[..at].matches('\n').count() as u32 + 1;
    let col = (at - src[..at].rfind('\n').map_or(0, |i| i + 1)) as u32 + 1;
    (src.replacen(from, to, 1), line, col)
}

/// The single checker error of `src`: code, line, column, message.
fn one(src: &str) -> (Code, u32, u32, String) {
    let (_, d) = check_str(src, "m.yaml");
    assert_eq!(d.len(), 1, "exactly one error expected, got:\n{d}");
    let e = &d.errors()[0];
    (e.code, e.span.line, e.span.col, e.message.clone())
}

const PLANT: &str = "      type: mass_spring_damper\n      mass: 1 kg";

/// The velocity-source model with its plant's params `{ <params> }`, and that model's single
/// checker error (code and message).
fn vm_plant(params: &str) -> (Code, String) {
    let from = "    params: { type: velocity_source, mass: 1 kg, damping: 1 N*s/m }\n\nconnections";
    let (src, _, _) = edit(
        VM,
        from,
        &format!("    params: {{ {params} }}\n\nconnections"),
    );
    let (code, _, _, msg) = one(&src);
    (code, msg)
}

fn one_dof(src: &str) -> easc_core::ScenarioConfig<1> {
    match load_str(src, "m.yaml").unwrap().scenario {
        AnyScenario::D1(c) => c,
        other => panic!("1 DOF expected, got {}", other.dimension()),
    }
}

#[test]
fn every_type_lowers_to_its_kind_with_its_parameters() {
    // the spring model: both physical systems are springs, with the values written
    let c = one_dof(SPRING);
    let mut spring = MassSpringDamperParams::new([1.0], [1.0], [30.0]);
    assert_eq!(c.plant, PlantKind::MassSpringDamper(spring));
    assert_eq!(
        c.easc.energy_estimator.robot_model,
        PlantKind::MassSpringDamper(spring)
    );
    let (src, _, _) = edit(
        SPRING,
        "      rest_position: 0 m",
        "      rest_position: 0.25 m",
    );
    spring.rest_position = [0.25];
    assert_eq!(one_dof(&src).plant, PlantKind::MassSpringDamper(spring));
    // the velocity-source model, with `type:` written and omitted (the causality's default)
    for src in [VM, VM_DEFAULT] {
        let c = one_dof(src);
        let vs = PlantKind::VelocitySource(VelocitySourceParams::new([1.0], [1.0]));
        assert_eq!(c.plant, vs);
        assert_eq!(c.easc.energy_estimator.robot_model, vs);
    }
    // a mass-damper robot model under a spring plant is a stack of its own
    let md = SPRING.replace(
        "type: mass_spring_damper, mass: 1 kg, damping: 1 N*s/m, stiffness: 30 N/m",
        "mass: 1 kg, damping: 1 N*s/m",
    );
    let c = one_dof(&md);
    assert_eq!(c.easc.energy_estimator.robot_model.name(), "mass_damper");
    assert_eq!(c.plant.name(), "mass_spring_damper");
}

#[test]
fn a_spring_too_stiff_for_the_period_is_named_where_written() {
    // sqrt(k/m)*T = sqrt(1e9)*1e-3 = 31.6 rad is fine; at T = 1 s it is 31623 rad > 1000
    let (src, _, _) = edit(
        SPRING,
        "rates: { loop: 1 ms, sequence: 1 ms }",
        "rates: { loop: 1 s, sequence: 1 s }",
    );
    let (src, l, c) = edit(&src, "      stiffness: 30 N/m", "      stiffness: 1e9 N/m");
    let err = load_str(&src, "m.yaml").unwrap_err();
    let e = &err.errors()[0];
    assert_eq!(e.code, Code::Core, "{err}");
    assert!(e.message.contains("plant.stiffness[0]"), "{}", e.message);
    assert_eq!(
        (e.span.line, e.span.col),
        (l, c + "      stiffness: ".len() as u32),
        "{err}"
    );
}

#[test]
fn a_key_of_another_type_is_named_where_written() {
    // stiffness on a mass-damper
    let (src, l, c) = edit(
        SPRING,
        "      type: mass_spring_damper\n      mass",
        "      type: mass_damper\n      mass",
    );
    let (src, _, _) = edit(&src, "      rest_position: 0 m\n", "");
    let (code, line, col, msg) = one(&src);
    assert_eq!(code, Code::UnknownKey);
    assert_eq!(line, l + 3, "{msg}");
    assert_eq!(col, c + "      stiffness: ".len() as u32);
    assert!(
        msg.contains("`cart.params.stiffness`") && msg.contains("type: mass_damper"),
        "{msg}"
    );
    // integrator on a velocity source: no other type of its causality takes it
    let (code, msg) =
        vm_plant("type: velocity_source, mass: 1 kg, damping: 1 N*s/m, integrator: exact_zoh");
    assert_eq!(code, Code::UnknownKey);
    assert!(msg.contains("`cart.params.integrator`"), "{msg}");
}

#[test]
fn a_missing_stiffness_is_named() {
    let (src, _, _) = edit(SPRING, ", stiffness: 30 N/m }", " }");
    let (code, _, _, msg) = one(&src);
    assert_eq!(code, Code::MissingKey);
    assert!(msg.contains("`robot_model.params.stiffness`"), "{msg}");
}

#[test]
fn a_type_of_the_other_causality_is_refused() {
    let (src, l, c) = edit(
        SPRING,
        PLANT,
        "      type: velocity_source\n      mass: 1 kg",
    );
    let (src, _, _) = edit(
        &src,
        "      stiffness: 30 N/m\n      rest_position: 0 m\n",
        "",
    );
    let (code, line, col, msg) = one(&src);
    assert_eq!(code, Code::BadChoice);
    assert_eq!((line, col), (l, c + "      type: ".len() as u32));
    assert!(
        msg.contains("velocity_source") && msg.contains("force"),
        "{msg}"
    );
    let (code, msg) =
        vm_plant("type: mass_spring_damper, mass: 1 kg, damping: 1 N*s/m, stiffness: 1 N/m");
    assert_eq!(code, Code::BadChoice, "{msg}");
    assert!(
        msg.contains("steered by force") && msg.contains("steers by velocity"),
        "{msg}"
    );
    // an unknown type is a bad choice listing the table
    let (src, _, _) = edit(SPRING, PLANT, "      type: pendulum\n      mass: 1 kg");
    let (_, d) = check_str(&src, "m.yaml");
    assert!(d.codes().contains(&Code::BadChoice), "{d}");
    assert!(d.to_string().contains("mass_spring_damper"), "{d}");
}

#[test]
fn spring_ranges_are_the_core_table() {
    let (src, _, c) = edit(
        SPRING,
        "      stiffness: 30 N/m",
        "      stiffness: -30 N/m",
    );
    let (code, _, col, msg) = one(&src);
    assert_eq!(code, Code::OutOfRange);
    assert_eq!(col, c + "      stiffness: ".len() as u32);
    let lim = easc_core::limits::SPRING_STIFFNESS;
    assert!(msg.contains("`cart.params.stiffness`"), "{msg}");
    let text = check_str(&src, "m.yaml").1.to_string();
    assert!(text.contains(&lim.interval()), "{text}");
    let (src, _, _) = edit(SPRING, "rest_position: 0 m", "rest_position: 1e5 m");
    assert_eq!(one(&src).0, Code::OutOfRange);
}

#[test]
fn a_velocity_law_needs_a_virtual_damper() {
    for (from, name) in [
        (
            "kp: 400 N/m, ki: 0 N/(m*s), kd: 20 N*s/m }\n      observer",
            "pid",
        ),
        (
            "kp: 400 N/m, ki: 0 N/(m*s), kd: 20 N*s/m }\n          robot_model",
            "lc_model",
        ),
    ] {
        let to = from.replace("kd: 20", "kd: 0");
        let (src, _, c) = edit(VM, from, &to);
        let (code, _, col, msg) = one(&src);
        assert_eq!(code, Code::OutOfRange, "{msg}");
        assert_eq!(col, c + "kp: 400 N/m, ki: 0 N/(m*s), kd: ".len() as u32);
        assert!(msg.contains(&format!("`{name}.params.kd[0]`")), "{msg}");
    }
    // the same gains are fine on force/position (a PD with kd = 0 is a P controller)
    let (src, _, _) = edit(
        SPRING,
        "kd: 40 N*s/m }\n      observer",
        "kd: 0 N*s/m }\n      observer",
    );
    assert!(check_str(&src, "m.yaml").1.is_empty());
}
