use crate::error::{finite, non_negative, Result};

/// The optional environment-model slot of the energy estimator and the plant (paper Fig. 5).
///
/// An environment applies a force that depends on the robot's state. It is evaluated at the
/// start of each sample interval and held with the controller's force over the interval.
pub trait Environment<const N: usize> {
    /// Force the environment applies on the robot [N] at position `x` [m], velocity `v` [m/s].
    fn force(&self, x: &[f64; N], v: &[f64; N]) -> [f64; N];
}

/// A one-sided spring–damper wall per DOF: beyond `position`, it pushes back with
/// `−k (x − x_wall) − c v` (never pulls).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact<const N: usize> {
    /// Wall position per DOF [m].
    pub position: [f64; N],
    /// Contact stiffness [N/m], ≥ 0.
    pub stiffness: [f64; N],
    /// Contact damping [N·s/m], ≥ 0.
    pub damping: [f64; N],
}

impl<const N: usize> WallContact<N> {
    /// Validate the parameters.
    pub fn new(position: [f64; N], stiffness: [f64; N], damping: [f64; N]) -> Result<Self> {
        for i in 0..N {
            finite(
                || format!("environment.position[{i}]"),
                position[i],
                "a finite position [m]",
            )?;
            non_negative(
                || format!("environment.stiffness[{i}]"),
                stiffness[i],
                "a stiffness >= 0 [N/m]",
            )?;
            non_negative(
                || format!("environment.damping[{i}]"),
                damping[i],
                "a damping >= 0 [N*s/m]",
            )?;
        }
        Ok(Self {
            position,
            stiffness,
            damping,
        })
    }
}

impl<const N: usize> Environment<N> for WallContact<N> {
    fn force(&self, x: &[f64; N], v: &[f64; N]) -> [f64; N] {
        let mut f = [0.0; N];
        for i in 0..N {
            let pen = x[i] - self.position[i];
            if pen > 0.0 {
                f[i] = (-self.stiffness[i] * pen - self.damping[i] * v[i]).min(0.0);
            }
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn wall_pushes_only_when_penetrated() {
        let w = WallContact::new([1.0], [100.0], [0.0]).unwrap();
        assert_eq!(w.force(&[0.5], &[1.0]), [0.0]);
        assert_eq!(w.force(&[1.1], &[0.0]), [-100.0 * (1.1 - 1.0)]);
        assert!(WallContact::new([1.0], [-1.0], [0.0]).is_err());
    }
}
