//! The physical systems a model can name (`type:` of a `plant` or `robot_model`), as data, and
//! the enum a host steps when the kind is chosen at run time.

use super::{
    MassDamper, MassDamperParams, MassSpringDamper, MassSpringDamperParams, PhysicalSystem,
    VelocitySource, VelocitySourceParams,
};
use crate::error::{Error, Result};
use crate::ports::{Force, ForcePosition, Position, Quantity, Velocity};

/// One physical-system type as the model language names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlantType {
    /// Name in model files (`type: mass_spring_damper`).
    pub name: &'static str,
    /// The steering quantity of its port (force: eq. 1, velocity: eq. 2); the feedback is the
    /// conjugate ([`Quantity::feedback_of`]).
    pub steering: Quantity,
    /// Parameter keys it takes.
    pub params: &'static [&'static str],
    /// Of those, the ones without a default.
    pub required: &'static [&'static str],
    /// What it is, for documentation.
    pub role: &'static str,
    /// `None`: the core builds it (its stacks are in `easc_stacks!`). `Some(what)`: a crate
    /// outside the core hosts it through a [`PluginStack`](crate::stack::PluginStack) named in
    /// `with_stack!(.., plugins: [..])`; `what` names the crate and the cargo feature that
    /// brings it, for the error of a host built without it.
    pub host: Option<&'static str>,
}

/// The names of [`PLANT_TYPES`], in its order (for the model language's choice lists).
pub const PLANT_TYPE_NAMES: &[&str] = &[
    "mass_damper",
    "velocity_source",
    "mass_spring_damper",
    "mujoco",
];

/// Every physical-system type, the default of each causality first.
pub const PLANT_TYPES: &[PlantType] = &[
    PlantType {
        name: "mass_damper",
        steering: Quantity::Force,
        params: &["mass", "damping", "position", "velocity", "integrator"],
        required: &["mass", "damping"],
        role: "a mass with viscous friction per DOF, m v' = F - b v",
        host: None,
    },
    PlantType {
        name: "velocity_source",
        steering: Quantity::Velocity,
        params: &["mass", "damping", "position", "velocity"],
        required: &["mass", "damping"],
        role: "an ideal velocity drive on a mass with viscous friction; feedback: the impulse delivered",
        host: None,
    },
    PlantType {
        name: "mass_spring_damper",
        steering: Quantity::Force,
        params: &[
            "mass",
            "damping",
            "stiffness",
            "rest_position",
            "position",
            "velocity",
        ],
        required: &["mass", "damping", "stiffness"],
        role: "a mass on a spring with viscous friction per DOF, m x'' = F - b x' - k (x - x_rest)",
        host: None,
    },
    PlantType {
        name: "mujoco",
        steering: Quantity::Force,
        params: &[
            "robot",
            "payload",
            "damping",
            "friction",
            "obstacle_center",
            "obstacle_size",
            "position",
            "velocity",
        ],
        required: &["robot"],
        role: "a rigid-body robot of a published description simulated in MuJoCo: joint torques in, joint angles out; payload on the last link, joint damping and dry friction added per joint; an obstacle box (MuJoCo geometry) in its world",
        host: Some("a plant type this build hosts: `mujoco` needs crate easc-mujoco, that is easc built with the cargo feature `mujoco` (cargo build --release -p easc-cli --features mujoco; Python: easc-python's feature `mujoco`)"),
    },
];

/// A robot description the `mujoco` plant type names (`robot: panda`): the model file ships
/// with crate easc-mujoco (`models/<name>.urdf`, converted from example-robot-data 6.0.0);
/// its joint DOF here are the description's (easc-mujoco's tests compile each file and compare).
#[derive(Debug, PartialEq, Eq)]
pub struct RobotDescription {
    /// Name in model files.
    pub name: &'static str,
    /// Joint degrees of freedom (actuated hinge joints).
    pub dof: usize,
    /// Where the description comes from.
    pub source: &'static str,
}

/// The robot descriptions (`robot:` of a `type: mujoco` plant or robot model).
pub const ROBOTS: &[RobotDescription] = &[
    RobotDescription {
        name: "planar2",
        dof: 2,
        source: "a planar 2-link arm with a closed form (easc-mujoco models/planar2.urdf)",
    },
    RobotDescription {
        name: "panda",
        dof: 7,
        source: "Franka Emika Panda, example-robot-data 6.0.0 panda.urdf (fingers fixed)",
    },
    RobotDescription {
        name: "ur5",
        dof: 6,
        source: "Universal Robots UR5, example-robot-data 6.0.0 ur5.urdf",
    },
];

/// The names of [`ROBOTS`], in its order (the model language's choice list).
pub const ROBOT_NAMES: &[&str] = &["planar2", "panda", "ur5"];

impl RobotDescription {
    /// The description named `name`.
    pub fn named(name: &str) -> Option<&'static RobotDescription> {
        ROBOTS.iter().find(|r| r.name == name)
    }
}

/// The parameters of a `mujoco` plant or robot model: which robot and what is added to its
/// description. The robot's inertia is the description's (MuJoCo computes M(q)); joint values
/// are in joint space (rad, N·m: the model language's m and N stand for them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotParams<const N: usize> {
    /// The robot description.
    pub robot: &'static RobotDescription,
    /// Point mass on the last link's centre of mass [kg] (unmodelled by a nominal model).
    pub payload: f64,
    /// Viscous damping added to each joint [N·m·s/rad].
    pub damping: [f64; N],
    /// Dry friction (MuJoCo frictionloss) added to each joint [N·m].
    pub friction: [f64; N],
    /// Centre of an obstacle box in the robot's world frame [m].
    pub obstacle_center: [f64; 3],
    /// Edge lengths of the obstacle box [m]; all 0: no obstacle.
    pub obstacle_size: [f64; 3],
    /// Initial joint angles [rad].
    pub position: [f64; N],
    /// Initial joint velocities [rad/s].
    pub velocity: [f64; N],
    /// Not a parameter of a rigid-body robot (its inertia is the description's): 1 per joint,
    /// for the accessors every kind shares ([`PlantKind::mass`]).
    pub mass: [f64; N],
}

impl<const N: usize> RobotParams<N> {
    /// `robot` at rest at `position`, nothing added.
    pub fn new(robot: &'static RobotDescription, position: [f64; N]) -> Self {
        Self {
            robot,
            payload: 0.0,
            damping: [0.0; N],
            friction: [0.0; N],
            obstacle_center: [0.0; 3],
            obstacle_size: [0.0; 3],
            position,
            velocity: [0.0; N],
            mass: [1.0; N],
        }
    }
}

/// THE list of runnable stacks: one line per supported combination of the plant's kind and
/// the robot model's kind (of one causality), the control law of that causality and the
/// zero-sized [`Stack`](crate::stack::Stack) type it names. It calls
/// `$crate::$callback! { $args Name: Law, PlantVariant, RobotModelVariant; ... }`; the stack
/// types ([`crate::stack`]) and [`with_stack!`](crate::with_stack) are generated from it.
/// `the_stack_list_covers_every_pair_of_one_causality` (below) checks it against
/// [`PLANT_TYPES`]: a new plant kind adds its entry there, its variant to [`PlantKind`] and its
/// lines here.
#[doc(hidden)]
#[macro_export]
macro_rules! easc_stacks {
    ($callback:ident $args:tt) => {
        $crate::$callback! { $args
            PaperStack: Pid, MassDamper, MassDamper;
            SpringModelStack: Pid, MassDamper, MassSpringDamper;
            SpringPlantStack: Pid, MassSpringDamper, MassDamper;
            SpringStack: Pid, MassSpringDamper, MassSpringDamper;
            VelocityStack: VelocityLaw, VelocitySource, VelocitySource;
        }
    };
}

impl PlantType {
    /// The type named `name`.
    pub fn named(name: &str) -> Option<&'static PlantType> {
        PLANT_TYPES.iter().find(|t| t.name == name)
    }
    /// The type a `plant`/`robot_model` without `type:` has on a port steered by `steering`.
    pub fn default_for(steering: Quantity) -> Option<&'static PlantType> {
        PLANT_TYPES.iter().find(|t| t.steering == steering)
    }
    /// Names of the types whose port is steered by `steering`, for messages.
    pub fn names_for(steering: Quantity) -> String {
        let v: Vec<&str> = PLANT_TYPES
            .iter()
            .filter(|t| t.steering == steering)
            .map(|t| t.name)
            .collect();
        v.join(", ")
    }
}

/// A physical system chosen at run time, with its parameters: one variant per entry of
/// [`PLANT_TYPES`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantKind<const N: usize> {
    /// `mass_damper` ([`MassDamper`]).
    MassDamper(MassDamperParams<N>),
    /// `velocity_source` ([`VelocitySource`]).
    VelocitySource(VelocitySourceParams<N>),
    /// `mass_spring_damper` ([`MassSpringDamper`]).
    MassSpringDamper(MassSpringDamperParams<N>),
    /// `mujoco`: a rigid-body robot, hosted outside the core ([`PlantType::host`]).
    Robot(RobotParams<N>),
}

impl<const N: usize> PlantKind<N> {
    /// Its entry in [`PLANT_TYPES`].
    pub fn plant_type(&self) -> &'static PlantType {
        let i = match self {
            PlantKind::MassDamper(_) => 0,
            PlantKind::VelocitySource(_) => 1,
            PlantKind::MassSpringDamper(_) => 2,
            PlantKind::Robot(_) => 3,
        };
        &PLANT_TYPES[i]
    }

    /// Name in model files.
    pub fn name(&self) -> &'static str {
        self.plant_type().name
    }

    /// Build a force/position physical system (`prefix` names it in errors, e.g. `plant`); a
    /// velocity-source kind is refused naming `prefix.type`.
    pub fn build(&self, prefix: &str, period: f64) -> Result<AnyPlant<N>> {
        match self {
            PlantKind::MassDamper(p) => {
                MassDamper::new(prefix, *p, period).map(AnyPlant::MassDamper)
            }
            PlantKind::MassSpringDamper(p) => {
                MassSpringDamper::new(prefix, *p, period).map(AnyPlant::MassSpringDamper)
            }
            PlantKind::VelocitySource(_) => Err(self.wrong_port(prefix, Quantity::Force)),
            PlantKind::Robot(_) => Err(self.unhosted(prefix)),
        }
    }

    /// Build a velocity/momentum physical system; a force/position kind is refused naming
    /// `prefix.type`.
    pub fn build_velocity(&self, prefix: &str, period: f64) -> Result<VelocitySource<N>> {
        match self {
            PlantKind::VelocitySource(p) => VelocitySource::new(prefix, *p, period),
            _ => Err(self.wrong_port(prefix, Quantity::Velocity)),
        }
    }

    /// The error for a kind only a crate outside the core hosts ([`PlantType::host`]), in a
    /// host built without it: names `prefix.type` and what to build.
    pub fn unhosted(&self, prefix: &str) -> Error {
        let param = crate::config::physical_param(prefix, "type").map(crate::config::ParamKey::of);
        Error::InvalidParameter {
            name: param.map_or_else(|| format!("{prefix}.type"), |k| k.to_string()),
            value: self.name().to_string(),
            expected: self
                .plant_type()
                .host
                .unwrap_or("a plant type this build of easc hosts"),
            param,
        }
    }

    fn wrong_port(&self, prefix: &str, steering: Quantity) -> Error {
        Error::InvalidParameter {
            name: format!("{prefix}.type"),
            value: format!(
                "{} (steered by {})",
                self.name(),
                self.plant_type().steering.name()
            ),
            expected: match steering {
                Quantity::Velocity => {
                    "a physical system steered by velocity (velocity_momentum causality): velocity_source"
                }
                _ => {
                    "a physical system steered by force (force_position causality): mass_damper or mass_spring_damper"
                }
            },
            param: None,
        }
    }
}

macro_rules! each_kind {
    ($s:expr, $p:ident => $e:expr) => {
        match $s {
            PlantKind::MassDamper($p) => $e,
            PlantKind::VelocitySource($p) => $e,
            PlantKind::MassSpringDamper($p) => $e,
            PlantKind::Robot($p) => $e,
        }
    };
}

impl<const N: usize> PlantKind<N> {
    /// The steering quantity of its port (which causality it takes).
    pub fn steering(&self) -> Quantity {
        self.plant_type().steering
    }

    /// The kind of type `name` with this one's mass, damping, initial position and velocity
    /// (its own other parameters at their defaults); `None` for a name not in [`PLANT_TYPES`].
    pub fn with_type(&self, name: &str) -> Option<Self> {
        let (m, b, x, v) = (
            *self.mass(),
            *self.damping(),
            *self.initial_position(),
            *self.initial_velocity(),
        );
        Some(match name {
            "mass_damper" => PlantKind::MassDamper(MassDamperParams {
                position: x,
                velocity: v,
                ..MassDamperParams::new(m, b)
            }),
            "velocity_source" => PlantKind::VelocitySource(VelocitySourceParams {
                position: x,
                velocity: v,
                ..VelocitySourceParams::new(m, b)
            }),
            "mass_spring_damper" => PlantKind::MassSpringDamper(MassSpringDamperParams {
                position: x,
                velocity: v,
                ..MassSpringDamperParams::new(m, b, [0.0; N])
            }),
            "mujoco" => PlantKind::Robot(RobotParams {
                velocity: v,
                ..RobotParams::new(&ROBOTS[0], x)
            }),
            _ => return None,
        })
    }

    /// Mass per DOF [kg].
    pub fn mass(&self) -> &[f64; N] {
        each_kind!(self, p => &p.mass)
    }
    /// Viscous friction per DOF [N·s/m].
    pub fn damping(&self) -> &[f64; N] {
        each_kind!(self, p => &p.damping)
    }
    /// Initial position [m].
    pub fn initial_position(&self) -> &[f64; N] {
        each_kind!(self, p => &p.position)
    }
    /// Initial velocity [m/s].
    pub fn initial_velocity(&self) -> &[f64; N] {
        each_kind!(self, p => &p.velocity)
    }

    /// Mass per DOF [kg], to change.
    pub fn mass_mut(&mut self) -> &mut [f64; N] {
        each_kind!(self, p => &mut p.mass)
    }
    /// Viscous friction per DOF [N·s/m], to change.
    pub fn damping_mut(&mut self) -> &mut [f64; N] {
        each_kind!(self, p => &mut p.damping)
    }
    /// Initial position [m], to change.
    pub fn initial_position_mut(&mut self) -> &mut [f64; N] {
        each_kind!(self, p => &mut p.position)
    }
    /// Initial velocity [m/s], to change.
    pub fn initial_velocity_mut(&mut self) -> &mut [f64; N] {
        each_kind!(self, p => &mut p.velocity)
    }

    /// The same kind with every per-DOF value of `k` (1 DOF) on `N` identical DOF.
    pub fn broadcast(k: &PlantKind<1>) -> Self {
        let a = |x: [f64; 1]| [x[0]; N];
        match k {
            PlantKind::MassDamper(p) => PlantKind::MassDamper(MassDamperParams {
                mass: a(p.mass),
                damping: a(p.damping),
                position: a(p.position),
                velocity: a(p.velocity),
                integrator: p.integrator,
            }),
            PlantKind::VelocitySource(p) => PlantKind::VelocitySource(VelocitySourceParams {
                mass: a(p.mass),
                damping: a(p.damping),
                position: a(p.position),
                velocity: a(p.velocity),
            }),
            PlantKind::MassSpringDamper(p) => PlantKind::MassSpringDamper(MassSpringDamperParams {
                mass: a(p.mass),
                damping: a(p.damping),
                stiffness: a(p.stiffness),
                rest_position: a(p.rest_position),
                position: a(p.position),
                velocity: a(p.velocity),
            }),
            PlantKind::Robot(p) => PlantKind::Robot(RobotParams {
                robot: p.robot,
                payload: p.payload,
                damping: a(p.damping),
                friction: a(p.friction),
                obstacle_center: p.obstacle_center,
                obstacle_size: p.obstacle_size,
                position: a(p.position),
                velocity: a(p.velocity),
                mass: a(p.mass),
            }),
        }
    }
}

impl<const N: usize> From<MassDamperParams<N>> for PlantKind<N> {
    fn from(p: MassDamperParams<N>) -> Self {
        PlantKind::MassDamper(p)
    }
}
impl<const N: usize> From<VelocitySourceParams<N>> for PlantKind<N> {
    fn from(p: VelocitySourceParams<N>) -> Self {
        PlantKind::VelocitySource(p)
    }
}
impl<const N: usize> From<MassSpringDamperParams<N>> for PlantKind<N> {
    fn from(p: MassSpringDamperParams<N>) -> Self {
        PlantKind::MassSpringDamper(p)
    }
}

/// A force/position physical system chosen at run time (what [`PlantKind::build`] returns);
/// implements [`PhysicalSystem`] by a `match` per call. See `benches/tick.rs`
/// (`tick/full_1dof_any_plant`) for its cost next to the concrete [`MassDamper`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyPlant<const N: usize> {
    /// A mass-damper.
    MassDamper(MassDamper<N>),
    /// A mass-spring-damper.
    MassSpringDamper(MassSpringDamper<N>),
}

macro_rules! each {
    ($s:expr, $p:ident => $e:expr) => {
        match $s {
            AnyPlant::MassDamper($p) => $e,
            AnyPlant::MassSpringDamper($p) => $e,
        }
    };
}

impl<const N: usize> PhysicalSystem<N> for AnyPlant<N> {
    type Port = ForcePosition;

    #[inline(always)]
    fn feedback(&self) -> Position<N> {
        each!(self, p => p.feedback())
    }
    #[inline(always)]
    fn advance(&mut self, force: &Force<N>, environment: &[f64; N]) {
        each!(self, p => p.advance(force, environment))
    }
    #[inline(always)]
    fn position(&self) -> Position<N> {
        each!(self, p => PhysicalSystem::position(p))
    }
    #[inline(always)]
    fn velocity(&self) -> Velocity<N> {
        each!(self, p => PhysicalSystem::velocity(p))
    }
    #[inline]
    fn kinetic_energy(&self) -> f64 {
        each!(self, p => PhysicalSystem::kinetic_energy(p))
    }
    fn kinetic_energy_at(&self, velocity: &Velocity<N>) -> Option<f64> {
        each!(self, p => p.kinetic_energy_at(velocity))
    }
    #[inline]
    fn potential_energy(&self) -> f64 {
        each!(self, p => p.potential_energy())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_and_the_enum_agree() {
        let kinds = [
            PlantKind::MassDamper(MassDamperParams::new([1.0], [1.0])),
            PlantKind::VelocitySource(VelocitySourceParams::new([1.0], [1.0])),
            PlantKind::MassSpringDamper(MassSpringDamperParams::new([1.0], [1.0], [4.0])),
            PlantKind::Robot(RobotParams::new(&ROBOTS[0], [0.0])),
        ];
        assert_eq!(PLANT_TYPES.len(), PLANT_TYPE_NAMES.len());
        for (k, (t, n)) in kinds.iter().zip(PLANT_TYPES.iter().zip(PLANT_TYPE_NAMES)) {
            assert_eq!(t.name, *n);
            assert_eq!(k.name(), t.name);
            assert_eq!(PlantType::named(t.name), Some(t));
            for r in t.required {
                assert!(t.params.contains(r), "{}: {r}", t.name);
            }
            let fp = k.build("plant", 1e-3);
            let vm = k.build_velocity("plant", 1e-3);
            let core = t.host.is_none();
            assert_eq!(
                fp.is_ok(),
                core && t.steering == Quantity::Force,
                "{}",
                t.name
            );
            assert_eq!(
                vm.is_ok(),
                core && t.steering == Quantity::Velocity,
                "{}",
                t.name
            );
            if !core {
                // hosted outside the core: the error names the type and the feature
                let e = fp.unwrap_err().to_string();
                assert!(
                    e.contains("plant.type") && e.contains("feature `mujoco`"),
                    "{e}"
                );
                continue;
            }
            let e = if t.steering == Quantity::Force {
                vm.unwrap_err()
            } else {
                fp.unwrap_err()
            };
            assert!(e.to_string().contains("plant.type"), "{e}");
        }
        assert_eq!(
            PlantType::default_for(Quantity::Force).unwrap().name,
            "mass_damper"
        );
        assert_eq!(
            PlantType::default_for(Quantity::Velocity).unwrap().name,
            "velocity_source"
        );
        assert_eq!(
            PlantType::names_for(Quantity::Force),
            "mass_damper, mass_spring_damper, mujoco"
        );
        assert_eq!(ROBOTS.len(), ROBOT_NAMES.len());
        for (r, n) in ROBOTS.iter().zip(ROBOT_NAMES) {
            assert_eq!(r.name, *n);
            assert_eq!(RobotDescription::named(n), Some(r));
        }
    }

    #[test]
    fn any_plant_steps_like_the_concrete_one() {
        let p = MassSpringDamperParams::new([2.0], [0.5], [30.0]);
        let mut a = PlantKind::MassSpringDamper(p).build("plant", 1e-3).unwrap();
        let mut c = MassSpringDamper::new("plant", p, 1e-3).unwrap();
        for k in 0..100 {
            let f = Force([(k as f64 * 0.1).sin()]);
            a.advance(&f, &[0.1]);
            c.advance(&f, &[0.1]);
        }
        assert_eq!(a.position(), PhysicalSystem::position(&c));
        assert_eq!(a.potential_energy(), c.potential_energy());
        assert_eq!(a.kinetic_energy(), PhysicalSystem::kinetic_energy(&c));
    }
}
