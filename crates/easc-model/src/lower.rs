//! Lowering a checked model to an `easc_core::ScenarioConfig<N>`.

use crate::ast::{Component, ModelAst, PValue, Params};
use crate::diag::{Code, Diagnostics, Span};
use crate::meta::{Causality, Quantity};
use easc_core::control::PidGains;
use easc_core::plant::{Integrator, MassDamperParams, WallContact};
use easc_core::sequence::{Adaptation, BudgetSource, Profile, Segment, TankServo};
use easc_core::{AnyScenario, ScenarioConfig, System};

struct Parts<'a> {
    planner: &'a Component,
    estimator: &'a Component,
    lc_model: &'a Component,
    robot_model: &'a Component,
    env_model: Option<&'a Component>,
    loop_controller: &'a Component,
    control_law: &'a Component,
    tank: &'a Component,
    plant: &'a Component,
    environment: Option<&'a Component>,
}

fn find<'a>(m: &'a ModelAst, kind: &str) -> Vec<&'a Component> {
    m.components.iter().filter(|c| c.kind == kind).collect()
}

fn parts<'a>(m: &'a ModelAst, d: &mut Diagnostics) -> Option<Parts<'a>> {
    let systems = find(m, "easc").len();
    if systems != 1 {
        d.error_help(
            Code::Unsupported,
            m.components_span,
            format!("the model holds {systems} control structures; the simulator runs one"),
            "`easc run` takes a model with one EaSC, one loop controller and one plant",
        );
        return None;
    }
    let one = |k: &str| find(m, k).into_iter().next();
    Some(Parts {
        planner: one("setpoint_computing")?,
        estimator: one("energy_estimator")?,
        lc_model: one("lc_model")?,
        robot_model: one("robot_model")?,
        env_model: one("environment_model"),
        loop_controller: one("loop_controller")?,
        control_law: one("control_law")?,
        tank: one("energy_tank")?,
        plant: one("plant")?,
        environment: one("environment"),
    })
}

fn gains<const N: usize>(p: &Params) -> PidGains<N> {
    PidGains {
        kp: p.vec("kp", 0.0),
        ki: p.vec("ki", 0.0),
        kd: p.vec("kd", 0.0),
        force_limit: p.vec("force_limit", f64::INFINITY),
    }
}

fn mass_damper<const N: usize>(p: &Params) -> MassDamperParams<N> {
    MassDamperParams {
        mass: p.vec("mass", 1.0),
        damping: p.vec("damping", 0.0),
        position: p.vec("position", 0.0),
        velocity: p.vec("velocity", 0.0),
        integrator: match p.choice("integrator", "exact_zoh") {
            "semi_implicit_euler" => Integrator::SemiImplicitEuler,
            _ => Integrator::ExactZoh,
        },
    }
}

fn wall<const N: usize>(p: &Params) -> WallContact<N> {
    WallContact {
        position: p.vec("position", 0.0),
        stiffness: p.vec("stiffness", 0.0),
        damping: p.vec("damping", 0.0),
    }
}

fn arr<const N: usize>(v: &[f64]) -> [f64; N] {
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x;
    }
    out
}

fn build<const N: usize>(m: &ModelAst, p: &Parts<'_>) -> ScenarioConfig<N> {
    let sp = &p.planner.params;
    let waypoints = match sp.get("waypoints") {
        Some(PValue::Waypoints(w)) => w
            .iter()
            .map(|(g, t)| Segment {
                goal: arr(g),
                duration: *t,
            })
            .collect(),
        _ => Vec::new(),
    };
    let adaptation = match sp.get("adaptation") {
        Some(PValue::Adaptation(policy, f)) if policy == "tank_servo" => {
            let d = TankServo::default();
            Adaptation::TankServo(TankServo {
                band: f.num("band", d.band),
                floor: f.num("floor", d.floor),
                min_rate: f.num("min_rate", d.min_rate),
                slew: f.num("slew", d.slew),
                kinetic_credit: f.num("kinetic_credit", d.kinetic_credit),
            })
        }
        _ => Adaptation::None,
    };
    ScenarioConfig {
        name: m.name.clone(),
        period: m.loop_period,
        duration: m.duration,
        plant: mass_damper(&p.plant.params),
        plant_environment: p.environment.map(|c| wall(&c.params)),
        model: mass_damper(&p.robot_model.params),
        model_environment: p.env_model.map(|c| wall(&c.params)),
        controller: gains(&p.control_law.params),
        lc_model: gains(&p.lc_model.params),
        controller_mass: p.loop_controller.params.vec("kinetic_mass", 1.0),
        start: sp.vec("start", 0.0),
        waypoints,
        profile: match sp.choice("profile", "linear") {
            "minimum_jerk" => Profile::MinimumJerk,
            _ => Profile::Linear,
        },
        tank_initial: p.tank.params.num("initial", 0.0),
        budget: match p.estimator.params.choice("budget", "lockstep") {
            "preview" => BudgetSource::Preview,
            _ => BudgetSource::Lockstep,
        },
        adaptation,
        goal_tolerance: sp.num("goal_tolerance", 0.01),
    }
}

/// Where a core parameter name (`plant.mass[0]`, `adaptation.band`) was written.
fn span_for(name: &str, p: &Parts<'_>, m: &ModelAst) -> Span {
    let head = name.split(['.', '[']).next().unwrap_or("");
    let c = match head {
        "plant" => Some(p.plant),
        "model" | "robot_model" => Some(p.robot_model),
        "controller" | "pid" => Some(p.control_law),
        "lc_model" => Some(p.lc_model),
        "adaptation" | "trajectory" | "start" | "waypoints" | "goal_tolerance" => Some(p.planner),
        "tank" | "tank_initial" => Some(p.tank),
        "environment" => p.environment.or(p.env_model),
        "duration" => return m.duration_span,
        _ => None,
    };
    c.map_or(m.components_span, |c| c.span)
}

/// The component, the path of a parameter as the model spells it, and where its value is
/// written, for a core parameter name such as `plant.mass[0]`, `tank.initial`,
/// `controller.mass[0]` or `trajectory.waypoints[1].goal[0]`.
fn locate(name: &str, key: &str, p: &Parts<'_>, m: &ModelAst) -> (String, Span) {
    let head = name.split(['.', '[']).next().unwrap_or("");
    let index = name
        .rfind('[')
        .filter(|_| name.ends_with(']'))
        .map_or("", |i| &name[i..]);
    let comp = match head {
        "plant" => Some(p.plant),
        "model" => Some(p.robot_model),
        "controller" if name.starts_with("controller.mass") => Some(p.loop_controller),
        "controller" => Some(p.control_law),
        "lc_model" => Some(p.lc_model),
        "trajectory" | "adaptation" | "goal_tolerance" => Some(p.planner),
        "tank" => Some(p.tank),
        "environment" => p.environment,
        "model_environment" => p.env_model,
        "duration" => return ("duration".into(), m.duration_span),
        _ => None,
    };
    let Some(c) = comp else {
        return (name.to_string(), m.components_span);
    };
    let find = |params: &Params, k: &str| params.0.iter().find(|(n, _, _)| n == k).map(|e| e.1);
    let (path, span) = match head {
        "trajectory" => {
            let rest = name.strip_prefix("trajectory.").unwrap_or(name);
            let top = if rest.starts_with("waypoints") {
                "waypoints"
            } else {
                "start"
            };
            (rest.to_string(), find(&c.params, top))
        }
        "adaptation" => {
            let inner = match c.params.get("adaptation") {
                Some(PValue::Adaptation(_, f)) => find(f, key),
                _ => None,
            };
            (
                format!("adaptation.{key}"),
                inner.or_else(|| find(&c.params, "adaptation")),
            )
        }
        _ => (format!("{key}{index}"), find(&c.params, key)),
    };
    (format!("{}.params.{path}", c.name), span.unwrap_or(c.span))
}

/// Lower a checked model. Problems the checker cannot see (the simulator's own limits, a
/// rejection by `easc-core`) are reported as `E601`/`E602`.
pub fn lower(m: &ModelAst, d: &mut Diagnostics) -> Option<AnyScenario> {
    let p = parts(m, d)?;
    refuse_unwired_plant_types(m, &p, d)?;
    if m.causality != Causality::ForcePosition {
        d.error_help(
            Code::Unsupported,
            m.causality_span,
            "the simulator runs force/position causality only; this model is velocity/momentum",
            "`causality: force_position`, or run it with an executor that supports eq. 2",
        );
        return None;
    }
    for c in &m.components {
        for pd in &c.ports {
            if let Some(q) = pd.quantity {
                if matches!(q, Quantity::Velocity | Quantity::Momentum) {
                    d.error_help(
                        Code::Unsupported,
                        pd.span,
                        format!(
                            "port `{}.{}` is a {}: the simulator runs force/position power ports only",
                            c.name,
                            pd.name,
                            q.name()
                        ),
                        "declare force/position ports, or use an executor that supports eq. 2",
                    );
                    return None;
                }
            }
        }
    }
    let any = match m.dimension {
        1 => AnyScenario::D1(build::<1>(m, &p)),
        2 => AnyScenario::D2(build::<2>(m, &p)),
        3 => AnyScenario::D3(build::<3>(m, &p)),
        6 => AnyScenario::D6(build::<6>(m, &p)),
        n => {
            d.error_help(
                Code::UnsupportedDimension,
                m.dimension_span,
                format!("`dimension` = {n} is not supported by the simulator"),
                format!("one of {:?}", easc_core::system::SUPPORTED_DIMENSIONS),
            );
            return None;
        }
    };
    // Let the core validate everything it would refuse at run time, now.
    let res = easc_core::with_scenario!(&any, cfg => System::new(cfg).map(|_| ()));
    if let Err(e) = res {
        if let easc_core::Error::OutOfRange { name, value, limit } = &e {
            // the one table of ranges (easc_core::limits): name the key where it is written
            let (path, span) = locate(name, limit.key, &p, m);
            let unit = if limit.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", limit.unit)
            };
            // the same words as the checker's own range errors (E105)
            d.error_help(
                Code::OutOfRange,
                span,
                format!(
                    "`{path}` = {}{unit} is out of range",
                    easc_core::limits::Num(*value)
                ),
                format!("expected a value in {} [{}]", limit.interval(), limit.unit),
            );
            return None;
        }
        let span = match &e {
            easc_core::Error::InvalidParameter { name, .. } => span_for(name, &p, m),
            _ => m.components_span,
        };
        d.error(
            Code::Core,
            span,
            format!("easc-core rejects the scenario: {e}"),
        );
        return None;
    }
    Some(any)
}

/// The simulator's configuration holds mass-dampers only: a `plant` or `robot_model` of another
/// `type:` is refused (E601) rather than run as a mass-damper. (The core has the types:
/// `easc_core::plant::PlantKind`.)
fn refuse_unwired_plant_types(m: &ModelAst, p: &Parts<'_>, d: &mut Diagnostics) -> Option<()> {
    for c in [p.plant, p.robot_model] {
        let Some(t) = crate::meta::plant_type(&c.params, m.causality) else {
            continue;
        };
        if t.name != "mass_damper" {
            let span = c
                .params
                .0
                .iter()
                .find(|(n, _, _)| n == "type")
                .map_or(c.span, |e| e.1);
            d.error_help(
                Code::Unsupported,
                span,
                format!(
                    "`{}` is a {}: `easc run` simulates mass_damper plants and robot models only",
                    c.name, t.name
                ),
                "`type: mass_damper`, or build the system from easc-core's plug-ins (System::from_layers)",
            );
            return None;
        }
    }
    Some(())
}
