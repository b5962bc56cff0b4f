//! The energy-aware sequence controller (EaSC, paper section 5.1–5.2, Fig. 3/4/5/6):
//! setpoint computing ([`Trajectory`] + [`Adaptation`]) and the [`EnergyEstimator`].

mod adaptation;
mod controller;
mod estimator;
mod trajectory;

pub use adaptation::{Adaptation, AdaptationKind, Guaranteed, Prediction, TankServo};
pub use controller::{BudgetSource, SequenceController, SequenceFeedback, SequenceOutput};
pub use estimator::{
    BudgetProfile, EnergyEstimator, Estimator, EstimatorOutput, LAZY_TOTAL_MAX_TICKS,
    PREVIEW_MAX_BYTES,
};
pub(crate) use trajectory::one_segment_position;
pub use trajectory::{Profile, Segment, Trajectory};
