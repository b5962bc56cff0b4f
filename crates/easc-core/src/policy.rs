//! What the loop layer does when the sequence layer falls silent or a tick is late: the model
//! language's `runtime:` section (`watchdog`, `deadline_miss`, `safe_behaviour`), as data every
//! host applies the same way.

/// What the loop layer does once its watchdog has tripped (latched until the run ends).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SafeBehaviour {
    /// Damp the robot to rest: `F = −Kd·v̂` with the control law's derivative gain per DOF and
    /// `v̂` the backward-difference velocity of the feedback.
    #[default]
    Brake,
    /// Hold the position measured when the watchdog tripped, with the control law.
    HoldPosition,
}

impl SafeBehaviour {
    /// Names in model files and on the command line, in the order of the variants.
    pub const NAMES: &'static [&'static str] = &["brake", "hold_position"];
    /// Name in model files.
    pub const fn name(self) -> &'static str {
        match self {
            SafeBehaviour::Brake => "brake",
            SafeBehaviour::HoldPosition => "hold_position",
        }
    }
    /// Parse a name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "brake" => Some(Self::Brake),
            "hold_position" => Some(Self::HoldPosition),
            _ => None,
        }
    }
}

impl std::fmt::Display for SafeBehaviour {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for SafeBehaviour {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::parse(s).ok_or_else(|| format!("`{s}` is not one of {}", Self::NAMES.join(", ")))
    }
}
