//! The whole control structure of paper Fig. 7 closed around a simulated physical system:
//! EaSC (setpoint computing + energy estimator) → loop controller (PID + energy observer) →
//! plant, with feedback and energy state flowing back.

pub use crate::config::{PaperScenario, ScenarioConfig};
use crate::control::{ControlLaw, Pid};
use crate::energy::{EnergyTank, TankFault};
use crate::error::{positive, Result};
use crate::layers::{Down, LoopLayer, LoopParams, SequenceLayer, TripCause, Up};
use crate::plant::{Environment, MassDamper, PhysicalSystem, WallContact};
use crate::ports::{Force, Position};
use crate::sequence::{EnergyEstimator, Estimator, SequenceController, Trajectory};
use crate::stack::{FeedbackOf, PaperStack, Stack, StackEstimator};

/// One row of a run's time series (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRecord<const N: usize> {
    /// Time [s].
    pub t: f64,
    /// Setpoint position [m].
    pub sp: [f64; N],
    /// Robot (plant) position [m].
    pub x: [f64; N],
    /// Robot-model position in the estimator [m].
    pub x_model: [f64; N],
    /// Robot (plant) velocity [m/s].
    pub v: [f64; N],
    /// Force from the loop controller [N].
    pub f: [f64; N],
    /// Energy budget of this tick [J].
    pub dh_budget: f64,
    /// Energy exchanged with the robot this tick [J].
    pub dh_ex: f64,
    /// Tank level [J].
    pub e_tank: f64,
    /// Kinetic energy reported by the loop controller [J].
    pub e_kin: f64,
    /// Potential energy in the control law [J].
    pub e_pot: f64,
    /// Time-scaling rate.
    pub rate: f64,
    /// Budget window open.
    pub in_window: bool,
    /// The passivity limiter scaled this tick's steering down.
    pub limited: bool,
    /// Energy the passivity limiter withheld this tick [J].
    pub withheld: f64,
    /// Battery charge after this tick [J] (0 without a battery account).
    pub battery: f64,
}

impl<const N: usize> Default for TickRecord<N> {
    fn default() -> Self {
        Self {
            t: 0.0,
            sp: [0.0; N],
            x: [0.0; N],
            x_model: [0.0; N],
            v: [0.0; N],
            f: [0.0; N],
            dh_budget: 0.0,
            dh_ex: 0.0,
            e_tank: 0.0,
            e_kin: 0.0,
            e_pot: 0.0,
            rate: 1.0,
            in_window: true,
            limited: false,
            withheld: 0.0,
            battery: 0.0,
        }
    }
}

/// A closed-loop system: the two layers closed around a simulated physical system (paper
/// Fig. 7) — the in-process host.
///
/// Generic over the control law `L`, the physical system `P` and its environment `E` (the
/// paper's use case, [`System::new`], is a [`Pid`] on a [`MassDamper`] with an optional
/// [`WallContact`]). Order within tick `k` (all signals of a power pair are taken in the same
/// tick):
/// 1. read `Fb(k)` from the physical system;
/// 2. sequence layer (every `divider` ticks, a burst) with the up message of tick `k−1` →
///    down message `sp(k)`, `ΔH_budget(k)`;
/// 3. loop layer → `ΔH_ex(k)`, `E_tank(k)`, `St(k)`, up message;
/// 4. the physical system integrates one interval with `St(k)` and the environment's force
///    held.
#[derive(Debug, Clone)]
pub struct System<
    const N: usize,
    L: ControlLaw<N> = Pid<N>,
    P: PhysicalSystem<N, Port = L::Port> = MassDamper<N>,
    E: Environment<N> + Clone + std::fmt::Debug = Option<WallContact<N>>,
    M: Estimator<N> = EnergyEstimator<N>,
> {
    sequence: SequenceLayer<N, M>,
    lc: LoopLayer<L, N>,
    plant: P,
    environment: E,
    burst: Vec<Down<N>>,
    slot: usize,
    period: f64,
    ticks: u64,
    total_ticks: u64,
    goal: [f64; N],
    goal_tolerance: f64,
}

impl<const N: usize> System<N> {
    /// Build and validate every component; errors name the parameter. The sequence layer runs
    /// at the configuration's `rates.sequence` (every `rates.sequence / rates.loop` loop ticks).
    pub fn new(cfg: &ScenarioConfig<N>) -> Result<Self> {
        // a divider that is not whole is refused by the range check, naming `rates.sequence`
        Self::multi_rate(cfg, cfg.rates.ratio())
    }

    /// Validate a configuration of any stack (as [`stack::validate`](crate::stack::validate)),
    /// without building the EaSC's preview (cheap: for batch and sweep front ends that check
    /// thousands of configurations).
    pub fn validate(cfg: &ScenarioConfig<N>) -> Result<()> {
        crate::stack::validate(cfg)
    }

    /// A system whose sequence layer runs every `divider` loop ticks (sequence period =
    /// `divider · period`). At each of its ticks the EaSC computes the next `divider` setpoints
    /// and budgets in a burst, from the feedback it has then; the loop layer consumes one
    /// per tick. `divider = 1` is [`System::new`]. The burst buffer is allocated here, once.
    pub fn multi_rate(cfg: &ScenarioConfig<N>, divider: u32) -> Result<Self> {
        crate::stack::system::<N, PaperStack>(cfg, divider)
    }

    /// The plant.
    pub fn plant(&self) -> &MassDamper<N> {
        &self.plant
    }
    /// The force the loop layer holds now [N].
    pub fn held_force(&self) -> Force<N> {
        *self.lc.held()
    }
}

impl<const N: usize, L, P, E, M> System<N, L, P, E, M>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N> + Clone + std::fmt::Debug,
    M: Estimator<N>,
{
    /// A system from its parts: any control law, physical system and environment (the
    /// plug-in constructor; [`System::new`] builds the paper's parts from a configuration).
    /// `total_ticks` includes tick 0.
    pub fn from_layers(
        sequence: SequenceLayer<N, M>,
        lc: LoopLayer<L, N>,
        plant: P,
        environment: E,
        total_ticks: u64,
        goal_tolerance: f64,
    ) -> Result<Self> {
        let goal = *sequence.controller().trajectory().goal();
        let period = lc.params().period;
        let divider = sequence.divider();
        Ok(Self {
            burst: crate::memory::try_vec(divider as u64, || {
                format!("the sequence burst of {divider} setpoints")
            })
            .map(|mut v| {
                v.resize(divider as usize, Down::default());
                v
            })?,
            sequence,
            lc,
            plant,
            environment,
            slot: 0,
            period,
            ticks: 0,
            total_ticks,
            goal,
            goal_tolerance,
        })
    }

    /// Number of ticks a full run takes (`duration/period + 1`, tick 0 at t = 0).
    pub fn total_ticks(&self) -> u64 {
        self.total_ticks
    }
    /// Ticks done so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }
    /// Sample period [s].
    pub fn period(&self) -> f64 {
        self.period
    }

    /// One tick of the whole structure, written into `rec`. Allocates nothing. The tick's two
    /// messages live only inside it (in registers); a host that forwards them calls
    /// [`step_messages`](Self::step_messages).
    #[inline]
    pub fn step(&mut self, rec: &mut TickRecord<N>) -> Result<()> {
        let (mut down, mut up) = (Down::default(), Up::default());
        self.step_messages(rec, &mut down, &mut up)
    }

    /// [`step`](Self::step), also handing out the tick's down message (the setpoint and budget
    /// the loop layer was offered) and up message (its feedback and energy state). On a
    /// refused tick `down` holds the message that was refused.
    #[inline(always)]
    pub fn step_messages(
        &mut self,
        rec: &mut TickRecord<N>,
        down: &mut Down<N>,
        up: &mut Up<N>,
    ) -> Result<()> {
        let k = self.ticks;
        let fb = self.plant.feedback();
        if self.burst.len() == 1 {
            self.sequence.next(down);
        } else {
            if self.slot == 0 {
                self.sequence.burst(&mut self.burst);
            }
            *down = self.burst[self.slot];
            self.slot += 1;
            if self.slot == self.burst.len() {
                self.slot = 0;
            }
        }
        self.lc.offer(down, k)?;
        let steering = self.lc.tick(k, &fb, up)?;
        let x = self.plant.position();
        let v = self.plant.velocity();
        let fe = self.environment.force(&x.0, &v.0);
        *rec = TickRecord {
            // `k as f64` of a u64 takes eight instructions, of an i64 one (the same value:
            // k < 2^63, a run has at most 1e10 + 1 ticks)
            t: k as i64 as f64 * self.period,
            sp: down.setpoint,
            x: x.0,
            x_model: down.x_model,
            v: v.0,
            f: up.steering,
            dh_budget: up.dh_budget,
            dh_ex: up.dh_ex,
            e_tank: up.e_tank,
            e_kin: up.e_kin,
            e_pot: up.e_pot,
            rate: down.rate,
            in_window: down.in_window,
            limited: self.lc.last_limited().active,
            withheld: self.lc.last_limited().withheld,
            battery: self.lc.battery_charge(),
        };
        self.plant.advance(&steering, &fe);
        self.sequence.feedback(up);
        self.ticks += 1;
        Ok(())
    }

    /// Ticks left to run.
    pub fn remaining_ticks(&self) -> u64 {
        self.total_ticks - self.ticks
    }

    /// Bytes an in-memory trace of the remaining ticks takes.
    pub fn trace_bytes(&self) -> u64 {
        crate::memory::bytes_for(self.remaining_ticks(), std::mem::size_of::<TickRecord<N>>())
    }

    /// Run to the end, recording every tick in memory. The trace is reserved once, up front,
    /// and fallibly: a trace that would not fit in the memory available to the process is
    /// refused with [`Error::TooLarge`] (naming the tick count, the estimate and the limit)
    /// before any tick runs. For long runs use [`run_with`](Self::run_with), which keeps
    /// nothing.
    pub fn run(&mut self) -> Result<Vec<TickRecord<N>>> {
        let n = self.remaining_ticks();
        let mut trace =
            crate::memory::try_vec(n, || format!("the in-memory trace of {n} ticks ({N} DOF)"))?;
        let mut rec = TickRecord::default();
        for _ in 0..n {
            self.step(&mut rec)?;
            trace.push(rec);
        }
        Ok(trace)
    }

    /// Run the remaining ticks, handing each record to `sink` as it is produced; nothing is kept,
    /// so memory stays constant whatever the length. `sink` returns
    /// [`ControlFlow::Break`](std::ops::ControlFlow::Break) to stop early (the record it was
    /// given is the last one). Returns the ticks run by this call.
    pub fn run_with(
        &mut self,
        mut sink: impl FnMut(&TickRecord<N>) -> std::ops::ControlFlow<()>,
    ) -> Result<u64> {
        let start = self.ticks;
        let mut rec = TickRecord::default();
        while self.ticks < self.total_ticks {
            self.step(&mut rec)?;
            if sink(&rec).is_break() {
                break;
            }
        }
        Ok(self.ticks - start)
    }

    /// The summary of a run whose records went through `builder`, from this system's goal,
    /// preview and plant (call after the run).
    pub fn finish_summary(&self, builder: SummaryBuilder<N>) -> Summary {
        let mut s = builder.finish(
            self.sequence_controller().preview().total(),
            self.plant.kinetic_energy(),
        );
        s.record_tank_fault(self.tank_fault(), self.period);
        s.events = *self.sequence.detector().events();
        s.record_energy_safety(&self.lc);
        s
    }

    /// Run the remaining ticks and summarise them in constant memory (no trace is kept): what
    /// [`simulate_summary`] does for any stack, for a host that picked its own.
    pub fn run_summary(&mut self) -> Result<Summary> {
        let mut b = self.summary_builder();
        self.run_with(|r| {
            b.push(r);
            std::ops::ControlFlow::Continue(())
        })?;
        Ok(self.finish_summary(b))
    }

    /// The summary of `trace`, a run of this system (call after the run).
    pub fn summarize(&self, trace: &[TickRecord<N>]) -> Summary {
        let mut b = self.summary_builder();
        for r in trace {
            b.push(r);
        }
        self.finish_summary(b)
    }

    /// A [`SummaryBuilder`] for this system's goal and tolerance.
    pub fn summary_builder(&self) -> SummaryBuilder<N> {
        SummaryBuilder::new(&self.goal, self.goal_tolerance)
    }

    /// The sequence layer.
    pub fn sequence_layer(&self) -> &SequenceLayer<N, M> {
        &self.sequence
    }
    /// The EaSC inside the sequence layer.
    pub fn sequence_controller(&self) -> &SequenceController<N, M> {
        self.sequence.controller()
    }
    /// The loop layer.
    pub fn loop_layer(&self) -> &LoopLayer<L, N> {
        &self.lc
    }
    /// The physical system.
    pub fn physical_system(&self) -> &P {
        &self.plant
    }
    /// The physical system, to write: a host whose robot lives outside this process (a
    /// driver, a plant in another language) sets its measured state here before each
    /// [`step_messages`](Self::step_messages) and reads the steering back from its up message.
    pub fn physical_system_mut(&mut self) -> &mut P {
        &mut self.plant
    }
    /// Latch the loop layer's safe behaviour from the next tick on, for a cause the host
    /// detected (a stall, a deadline policy); see [`LoopLayer::trip`].
    pub fn trip(&mut self, cause: TripCause) {
        self.lc.trip(self.ticks, cause);
    }
    /// Final waypoint [m].
    pub fn goal(&self) -> &[f64; N] {
        &self.goal
    }
    /// Goal tolerance [m].
    pub fn goal_tolerance(&self) -> f64 {
        self.goal_tolerance
    }
    /// Robot position now [m].
    pub fn position(&self) -> Position<N> {
        self.plant.position()
    }
    /// The tank's latched fault, if a ledger result ever left its range (see
    /// [`EnergyTank`]); its `first_op` is the tick index.
    pub fn tank_fault(&self) -> Option<TankFault> {
        self.lc.tank_fault()
    }
}

/// The components of a [`System`] of stack `S` except the EaSC, whose construction computes
/// the preview. Every host builds its layers here, so each is validated once, the same way:
/// [`Components::build`] for any stack (`Components::<N, S>::build(cfg)`, with `S` from
/// [`with_stack!`](crate::with_stack)), [`Components::new`] for the paper's
/// ([`PaperStack`](crate::stack::PaperStack)).
pub struct Components<const N: usize, S: Stack<N> = PaperStack> {
    /// Loop period [s].
    pub period: f64,
    /// `duration / period`, rounded.
    pub ticks: f64,
    /// The physical system (simulation hosts).
    pub plant: S::Plant,
    trajectory: Trajectory<N>,
    estimator: StackEstimator<N, S>,
    /// The loop layer.
    pub lc: LoopLayer<S::Law, N>,
}

impl<const N: usize> Components<N> {
    /// Validate `cfg` against the one table of ranges and build the paper's components
    /// ([`PaperStack`]: a mass-damper plant and robot model under a PID); a configuration of
    /// other kinds is refused naming `plant.type` (use [`build`](Self::build)).
    pub fn new(cfg: &ScenarioConfig<N>) -> Result<Self> {
        Self::build(cfg)
    }

    /// As [`new`](Self::new), with the robot's position at the start measured by the host
    /// (real hardware) instead of the configured plant's.
    pub fn with_initial(cfg: &ScenarioConfig<N>, initial: Option<Position<N>>) -> Result<Self> {
        Self::build_measured(cfg, initial)
    }
}

impl<const N: usize, S: Stack<N>> Components<N, S> {
    /// Validate `cfg` against the one table of ranges and build the components of stack `S`.
    pub fn build(cfg: &ScenarioConfig<N>) -> Result<Self> {
        Self::build_measured(cfg, None)
    }

    /// As [`build`](Self::build), with the robot's feedback at the start measured by the host
    /// (real hardware) instead of the configured plant's.
    pub fn build_measured(
        cfg: &ScenarioConfig<N>,
        initial: Option<FeedbackOf<N, S>>,
    ) -> Result<Self> {
        // Every parameter against the one table of ranges (crate::limits) first.
        crate::limits::check_scenario(cfg)?;
        let period = positive(
            || "rates.loop".into(),
            cfg.rates.loop_period,
            "a finite period > 0 [s]",
        )?;
        positive(
            || "duration".into(),
            cfg.duration,
            "a finite duration > 0 [s]",
        )?;
        let planner = &cfg.easc.setpoint_computing;
        positive(
            || "easc.setpoint_computing.goal_tolerance".into(),
            planner.goal_tolerance,
            "a finite distance > 0 [m]",
        )?;
        let ticks = (cfg.duration / period).round();
        if ticks > 1e10 {
            return Err(crate::config::ParamKey::of(&crate::config::DURATION)
                .invalid(format!("{}", cfg.duration), "at most 1e10 sample periods"));
        }
        let plant = S::plant(cfg, period)?;
        let plan = S::plan(planner, &cfg.easc.energy_estimator.robot_model, period)?;
        let trajectory = Trajectory::new(planner.start, &plan, planner.profile)?;
        let estimator = S::estimator(cfg, period)?;
        planner.adaptation.validate()?;
        let lcc = &cfg.loop_controller;
        let tank = EnergyTank::new(lcc.energy_tank.initial)?;
        let law = S::law(cfg, period, plant.position())?;
        let lc = LoopLayer::new(
            law,
            LoopParams::new(period, lcc.kinetic_mass),
            initial.unwrap_or_else(|| plant.feedback()),
            tank,
        )?
        .with_passivity(&lcc.passivity, *cfg.plant.initial_velocity())?
        .with_battery(&lcc.battery)?;
        Ok(Self {
            period,
            ticks,
            plant,
            trajectory,
            estimator,
            lc,
        })
    }

    /// The in-process host of these layers around `plant` and `environment`, with the sequence
    /// layer every `divider` loop ticks: [`stack::system`](crate::stack::system) with the
    /// configured plant, or any physical system on the loop layer's port (a host's own plant,
    /// for example one stepped in Python).
    pub fn into_system<P, E>(
        self,
        cfg: &ScenarioConfig<N>,
        divider: u32,
        plant: P,
        environment: E,
    ) -> Result<System<N, S::Law, P, E, StackEstimator<N, S>>>
    where
        P: PhysicalSystem<N, Port = <S::Law as ControlLaw<N>>::Port>,
        E: Environment<N> + Clone + std::fmt::Debug,
    {
        let sequence = self.sequence_layer(cfg, divider)?;
        System::from_layers(
            sequence,
            self.lc,
            plant,
            environment,
            self.ticks as u64 + 1,
            cfg.easc.setpoint_computing.goal_tolerance,
        )
    }

    /// The sequence layer of `cfg` at `divider` loop ticks per sequence tick (computes the
    /// preview when the budget source asks for it).
    pub fn sequence_layer(
        &self,
        cfg: &ScenarioConfig<N>,
        divider: u32,
    ) -> Result<SequenceLayer<N, StackEstimator<N, S>>> {
        let easc = SequenceController::new(
            self.trajectory.clone(),
            self.estimator.clone(),
            cfg.easc.energy_estimator.budget,
            cfg.easc.setpoint_computing.adaptation,
            self.period,
        )?;
        let fb0 = self.lc.observer().sampler.previous_feedback();
        let x0 = self.lc.law().position(fb0);
        SequenceLayer::new(easc, divider, x0, self.lc.tank().level())?
            .with_detector(&cfg.easc.detector)
            .with_reaction(cfg.easc.detector.reaction)
    }
}

/// Figures of merit of one run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    /// Σ ΔH_budget [J].
    pub budget_sent: f64,
    /// Σ ΔH_ex [J].
    pub energy_exchanged: f64,
    /// Σ ΔH_ex inside the budget window [J].
    pub energy_exchanged_in_window: f64,
    /// Preview budget of the nominal plan [J] (known before the run).
    pub preview_budget: f64,
    /// Time the budget window closed [s] (last tick inside it).
    pub window_end: f64,
    /// min E_tank in the window [J].
    pub e_tank_min_window: f64,
    /// max E_tank in the window [J].
    pub e_tank_max_window: f64,
    /// E_tank at the window's end [J].
    pub e_tank_end_window: f64,
    /// Share of window ticks with E_tank < 0.
    pub fraction_negative_window: f64,
    /// min E_tank after the window [J].
    pub e_tank_min_after: f64,
    /// max E_tank after the window [J].
    pub e_tank_max_after: f64,
    /// E_tank at the end [J].
    pub e_tank_final: f64,
    /// Energy returned after the window, E_tank(end) − E_tank(window end) [J].
    pub energy_returned_after_window: f64,
    /// First time from which the robot stays within tolerance of the goal [s]; `None` if never.
    pub goal_reached: Option<f64>,
    /// |x(end) − goal| [m].
    pub final_position_error: f64,
    /// max |x − x_model| [m].
    pub max_model_deviation: f64,
    /// Kinetic energy of the plant at the end [J].
    pub final_kinetic_energy: f64,
    /// Ticks simulated.
    pub ticks: u64,
    /// The tank's ledger left its range and saturated (see [`EnergyTank`]).
    pub tank_fault: bool,
    /// Time of the first saturated tick [s]; `None` without a fault.
    pub tank_fault_at: Option<f64>,
    /// Ledger operations affected by the fault (saturated, or a budget dropped).
    pub tank_fault_count: u64,
    /// What the sequence layer's fault and contact detector raised
    /// ([`Detector`](crate::layers::Detector)).
    pub events: crate::layers::Events,
    /// What the passivity limiter did, when it was on.
    pub passivity: Option<PassivitySummary>,
    /// The battery account's totals, when one was kept.
    pub battery: Option<crate::energy::BatteryTotals>,
}

/// What the loop layer's passivity limiter did over a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassivitySummary {
    /// The floor [J].
    pub floor: f64,
    /// Ticks whose steering was scaled down.
    pub limited_ticks: u64,
    /// Σ energy withheld [J] (see [`crate::layers::Limited::withheld`]).
    pub withheld: f64,
    /// Σ negative budget refused at the floor [J].
    pub refused: f64,
    /// Σ energy withheld that the tank could not have paid [J]
    /// ([`LoopCounters::unpaid_aj`](crate::layers::LoopCounters::unpaid_aj)).
    pub unpaid: f64,
}

/// The [`Summary`] of a run computed as it goes, one record at a time, in constant memory:
/// [`push`](Self::push) every tick's record, then [`finish`](Self::finish). The result is the
/// same, bit for bit, as [`Summary::from_trace`] over the same records.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryBuilder<const N: usize> {
    s: Summary,
    goal: [f64; N],
    tolerance: f64,
    window_ticks: u64,
    negative: u64,
    reached: Option<f64>,
    last: Option<([f64; N], f64)>,
}

impl<const N: usize> SummaryBuilder<N> {
    /// A builder for a run towards `goal` with the given goal tolerance [m].
    pub fn new(goal: &[f64; N], tolerance: f64) -> Self {
        Self {
            s: Summary {
                e_tank_min_window: f64::INFINITY,
                e_tank_max_window: f64::NEG_INFINITY,
                e_tank_min_after: f64::INFINITY,
                e_tank_max_after: f64::NEG_INFINITY,
                ..Default::default()
            },
            goal: *goal,
            tolerance,
            window_ticks: 0,
            negative: 0,
            reached: None,
            last: None,
        }
    }

    fn dist(&self, x: &[f64; N]) -> f64 {
        let mut d = 0.0;
        for i in 0..N {
            d += (x[i] - self.goal[i]) * (x[i] - self.goal[i]);
        }
        d.sqrt()
    }

    /// Account for one tick's record. Allocates nothing.
    #[inline]
    pub fn push(&mut self, r: &TickRecord<N>) {
        let s = &mut self.s;
        s.ticks += 1;
        s.budget_sent += r.dh_budget;
        s.energy_exchanged += r.dh_ex;
        if r.in_window {
            self.window_ticks += 1;
            s.energy_exchanged_in_window += r.dh_ex;
            s.e_tank_min_window = s.e_tank_min_window.min(r.e_tank);
            s.e_tank_max_window = s.e_tank_max_window.max(r.e_tank);
            s.e_tank_end_window = r.e_tank;
            s.window_end = r.t;
            if r.e_tank < 0.0 {
                self.negative += 1;
            }
        } else {
            s.e_tank_min_after = s.e_tank_min_after.min(r.e_tank);
            s.e_tank_max_after = s.e_tank_max_after.max(r.e_tank);
        }
        let mut dev = 0.0;
        for i in 0..N {
            dev += (r.x[i] - r.x_model[i]) * (r.x[i] - r.x_model[i]);
        }
        s.max_model_deviation = s.max_model_deviation.max(dev.sqrt());
        if self.dist(&r.x) <= self.tolerance {
            self.reached.get_or_insert(r.t);
        } else {
            self.reached = None;
        }
        self.last = Some((r.x, r.e_tank));
    }

    /// Ticks pushed so far.
    pub fn ticks(&self) -> u64 {
        self.s.ticks
    }

    /// The summary of the records pushed, with the plan's preview budget [J] and the plant's
    /// kinetic energy at the end [J].
    pub fn finish(self, preview_budget: f64, final_kinetic_energy: f64) -> Summary {
        let last = self.last.map(|(x, e_tank)| (self.dist(&x), e_tank));
        let mut s = self.s;
        s.preview_budget = preview_budget;
        s.final_kinetic_energy = final_kinetic_energy;
        if let Some((error, e_tank)) = last {
            s.e_tank_final = e_tank;
            s.final_position_error = error;
        }
        if s.e_tank_min_after == f64::INFINITY {
            s.e_tank_min_after = s.e_tank_final;
            s.e_tank_max_after = s.e_tank_final;
        }
        s.fraction_negative_window = if self.window_ticks > 0 {
            self.negative as f64 / self.window_ticks as f64
        } else {
            0.0
        };
        s.energy_returned_after_window = s.e_tank_final - s.e_tank_end_window;
        s.goal_reached = self.reached;
        s
    }
}

impl Summary {
    /// Fill [`passivity`](Self::passivity) and [`battery`](Self::battery) from the loop layer
    /// that ran (each `None` when the layer had no limiter or no battery).
    pub fn record_energy_safety<L: ControlLaw<N>, const N: usize>(&mut self, lc: &LoopLayer<L, N>) {
        let c = lc.counters();
        self.passivity = lc.passivity_floor().map(|floor| PassivitySummary {
            floor,
            limited_ticks: c.limited,
            withheld: c.withheld,
            refused: crate::energy::to_joules(c.refused_aj),
            unpaid: crate::energy::to_joules(c.unpaid_aj),
        });
        self.battery = lc.battery().map(|b| b.totals());
    }

    /// Compute from a trace (a [`SummaryBuilder`] fed every record).
    pub fn from_trace<const N: usize>(
        trace: &[TickRecord<N>],
        goal: &[f64; N],
        tolerance: f64,
        preview_budget: f64,
        final_kinetic_energy: f64,
    ) -> Self {
        let mut b = SummaryBuilder::new(goal, tolerance);
        for r in trace {
            b.push(r);
        }
        b.finish(preview_budget, final_kinetic_energy)
    }

    /// Record the tank fault of a finished run (`fault` from [`System::tank_fault`], `period`
    /// the loop period, so that the fault's tick index becomes a time).
    pub fn record_tank_fault(&mut self, fault: Option<TankFault>, period: f64) {
        self.tank_fault = fault.is_some();
        self.tank_fault_at = fault.map(|f| f.at(period));
        self.tank_fault_count = fault.map_or(0, |f| f.count);
    }

    /// [`record_tank_fault`](Self::record_tank_fault) from a system after its run.
    pub fn record_faults<const N: usize, L, P, E, M>(&mut self, sys: &System<N, L, P, E, M>)
    where
        L: ControlLaw<N>,
        P: PhysicalSystem<N, Port = L::Port>,
        E: Environment<N> + Clone + std::fmt::Debug,
        M: Estimator<N>,
    {
        self.record_tank_fault(sys.tank_fault(), sys.period());
    }

    /// Name/value pairs in a stable order (for JSON and tables).
    pub fn fields(&self) -> [(&'static str, Option<f64>); 21] {
        [
            ("budget_sent_J", Some(self.budget_sent)),
            ("energy_exchanged_J", Some(self.energy_exchanged)),
            (
                "energy_exchanged_in_window_J",
                Some(self.energy_exchanged_in_window),
            ),
            ("preview_budget_J", Some(self.preview_budget)),
            ("window_end_s", Some(self.window_end)),
            ("e_tank_min_window_J", Some(self.e_tank_min_window)),
            ("e_tank_max_window_J", Some(self.e_tank_max_window)),
            ("e_tank_end_window_J", Some(self.e_tank_end_window)),
            (
                "fraction_negative_window",
                Some(self.fraction_negative_window),
            ),
            ("e_tank_min_after_J", Some(self.e_tank_min_after)),
            ("e_tank_max_after_J", Some(self.e_tank_max_after)),
            ("e_tank_final_J", Some(self.e_tank_final)),
            (
                "energy_returned_after_window_J",
                Some(self.energy_returned_after_window),
            ),
            ("goal_reached_s", self.goal_reached),
            ("final_position_error_m", Some(self.final_position_error)),
            ("max_model_deviation_m", Some(self.max_model_deviation)),
            ("final_kinetic_energy_J", Some(self.final_kinetic_energy)),
            ("ticks", Some(self.ticks as f64)),
            ("tank_fault", Some(if self.tank_fault { 1.0 } else { 0.0 })),
            ("tank_fault_at_s", self.tank_fault_at),
            ("tank_fault_count", Some(self.tank_fault_count as f64)),
        ]
    }
}

/// Build, run and summarise a scenario, keeping the trace in memory (refused up front with
/// [`Error::TooLarge`] if it would not fit; see [`System::run`]).
/// Any stack ([`with_stack!`](crate::with_stack)), the sequence layer at the configuration's
/// rate.
pub fn simulate<const N: usize>(cfg: &ScenarioConfig<N>) -> Result<(Vec<TickRecord<N>>, Summary)> {
    crate::with_stack!(cfg, S => {
        let mut sys = crate::stack::system::<N, S>(cfg, cfg.rates.ratio())?;
        let trace = sys.run()?;
        let summary = sys.summarize(&trace);
        Ok((trace, summary))
    })
}

/// Build, run and summarise a scenario in constant memory (no trace is kept).
/// Any stack, as [`simulate`].
pub fn simulate_summary<const N: usize>(cfg: &ScenarioConfig<N>) -> Result<Summary> {
    crate::with_stack!(cfg, S => crate::stack::system::<N, S>(cfg, cfg.rates.ratio())?.run_summary())
}
