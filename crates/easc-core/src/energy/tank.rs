use crate::error::{Error, Result};

/// Attojoules per joule: the resolution of the tank's ledger.
pub const ATTOJOULES_PER_JOULE: f64 = 1e18;

/// Energy tank (paper eq. 5): `E_tank(k) = E_tank(k−1) + ΔH_budget(k) − ΔH_ex(k)`.
///
/// **Accounting.** Every quantum is rounded once to an integer number of attojoules (1e-18 J)
/// and added to 128-bit integer sums of energy *credited* (Σ ΔH_budget) and *debited*
/// (Σ ΔH_ex). Integer addition is exact and associative, so:
///
/// - a run of 10^9 ticks loses nothing to accumulation: the only error is the rounding of each
///   quantum to 1 aJ (≤ 0.5 aJ each, ≤ 5·10⁻¹⁰ J over 10^9 ticks in the worst case, far below the
///   ~10⁻¹⁶ relative precision of the `f64` quanta themselves for quanta above 10 mJ);
/// - the level does not depend on the order in which quanta arrive, which the distributed runtime
///   relies on ("credited = sent, exactly" over a lossless link);
/// - the range is ±1.7·10²⁰ J, beyond any robot.
///
/// `level = initial + credited − debited` holds exactly in attojoules at all times (a property
/// test checks it). A non-finite quantum is rejected with [`Error::NonFiniteEnergy`] and the
/// tank is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnergyTank {
    initial: i128,
    credited: i128,
    debited: i128,
}

/// A saved tank state (the ledger), for snapshot/restore and replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TankSnapshot {
    /// Initial level in attojoules.
    pub initial_aj: i128,
    /// Σ ΔH_budget in attojoules.
    pub credited_aj: i128,
    /// Σ ΔH_ex in attojoules.
    pub debited_aj: i128,
}

/// Round joules to attojoules (half away from zero). The caller guarantees finiteness.
#[inline(always)]
pub(crate) fn to_attojoules(j: f64) -> i128 {
    let a = j * ATTOJOULES_PER_JOULE;
    // Fast path: |a| < 2^62 fits an i64 (|ΔH| < 4.6 J per tick).
    if a.abs() < 4.611_686_018_427_388e18 {
        (a + 0.5f64.copysign(a)) as i64 as i128
    } else {
        a.round() as i128
    }
}

/// Attojoules to joules.
#[inline(always)]
pub(crate) fn to_joules(aj: i128) -> f64 {
    if let Ok(small) = i64::try_from(aj) {
        small as f64 / ATTOJOULES_PER_JOULE
    } else {
        aj as f64 / ATTOJOULES_PER_JOULE
    }
}

impl EnergyTank {
    /// A tank holding `initial` joules.
    pub fn new(initial: f64) -> Result<Self> {
        if !initial.is_finite() {
            return Err(Error::InvalidParameter {
                name: "tank.initial".into(),
                value: format!("{initial}"),
                expected: "a finite energy [J]",
            });
        }
        Ok(Self {
            initial: to_attojoules(initial),
            credited: 0,
            debited: 0,
        })
    }

    /// One tick of eq. 5. Returns the new level in joules.
    #[inline]
    pub fn update(&mut self, budget: f64, exchanged: f64) -> Result<f64> {
        if !budget.is_finite() {
            return Err(Error::NonFiniteEnergy {
                component: "energy tank",
                what: "dH_budget",
                value: budget,
            });
        }
        if !exchanged.is_finite() {
            return Err(Error::NonFiniteEnergy {
                component: "energy tank",
                what: "dH_ex",
                value: exchanged,
            });
        }
        self.credited += to_attojoules(budget);
        self.debited += to_attojoules(exchanged);
        Ok(self.level())
    }

    /// Credit a budget quantum only (the distributed runtime credits budgets as they arrive).
    #[inline]
    pub fn credit(&mut self, budget: f64) -> Result<f64> {
        self.update(budget, 0.0)
    }

    /// Credit an exact number of attojoules (a distributed runtime forwarding an integer ledger
    /// credits what was sent, to the attojoule, with no float round trip).
    #[inline]
    pub fn credit_attojoules(&mut self, aj: i128) -> f64 {
        self.credited += aj;
        self.level()
    }

    /// Debit an exchanged quantum only.
    #[inline]
    pub fn debit(&mut self, exchanged: f64) -> Result<f64> {
        self.update(0.0, exchanged)
    }

    /// Current level `E_tank` [J].
    #[inline]
    pub fn level(&self) -> f64 {
        to_joules(self.initial + self.credited - self.debited)
    }

    /// Current level in attojoules (exact).
    #[inline]
    pub fn level_attojoules(&self) -> i128 {
        self.initial + self.credited - self.debited
    }

    /// Initial level [J].
    pub fn initial(&self) -> f64 {
        to_joules(self.initial)
    }

    /// Σ ΔH_budget credited so far [J].
    pub fn credited(&self) -> f64 {
        to_joules(self.credited)
    }

    /// Σ ΔH_ex debited so far [J].
    pub fn debited(&self) -> f64 {
        to_joules(self.debited)
    }

    /// The ledger, exact.
    pub fn snapshot(&self) -> TankSnapshot {
        TankSnapshot {
            initial_aj: self.initial,
            credited_aj: self.credited,
            debited_aj: self.debited,
        }
    }

    /// Restore a ledger saved with [`snapshot`](Self::snapshot).
    pub fn restore(&mut self, s: TankSnapshot) {
        self.initial = s.initial_aj;
        self.credited = s.credited_aj;
        self.debited = s.debited_aj;
    }

    /// Back to the initial level with empty sums.
    pub fn reset(&mut self) {
        self.credited = 0;
        self.debited = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_closed_form() {
        let mut t = EnergyTank::new(0.5).unwrap();
        assert_eq!(t.level(), 0.5);
        let l = t.update(0.25, 0.125).unwrap();
        assert_eq!(l, 0.625);
        assert_eq!(t.credited(), 0.25);
        assert_eq!(t.debited(), 0.125);
        t.credit(1.0).unwrap();
        t.debit(2.0).unwrap();
        assert!((t.level() - (-0.375)).abs() < 1e-18);
    }

    #[test]
    fn faults_change_nothing() {
        let mut t = EnergyTank::new(1.0).unwrap();
        t.update(0.3, 0.1).unwrap();
        let before = t;
        for (b, e) in [
            (f64::NAN, 0.0),
            (0.0, f64::INFINITY),
            (f64::NEG_INFINITY, 1.0),
        ] {
            assert_eq!(t.update(b, e).unwrap_err().kind(), "non_finite_energy");
            assert_eq!(t, before);
        }
        assert!(EnergyTank::new(f64::NAN).is_err());
    }

    #[test]
    fn order_independent_and_exact() {
        // Adding the same quanta in any order gives the same ledger, bit for bit.
        let q: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 1013) as f64 * 1e-3 - 0.5)
            .collect();
        let mut a = EnergyTank::new(0.0).unwrap();
        let mut b = EnergyTank::new(0.0).unwrap();
        for x in &q {
            a.credit(*x).unwrap();
        }
        for x in q.iter().rev() {
            b.credit(*x).unwrap();
        }
        assert_eq!(a.snapshot(), b.snapshot());
    }

    #[test]
    fn ten_to_the_nine_ticks_lose_nothing() {
        // 10^9 ticks of the same quantum (a tenth of a millijoule, not a binary fraction): the
        // integer ledger equals the quantum's attojoule value times the count, exactly. A naive
        // f64 running sum drifts by ~1e-7 relative over such a run.
        let q = 1e-4_f64;
        let n: i128 = 1_000_000_000;
        let per = to_attojoules(q);
        let mut t = EnergyTank::new(0.0).unwrap();
        // Stepping 10^9 times in a unit test would take seconds in debug builds, so the ledger is
        // checked through restore: the sum of n identical quanta is n·q_aj by construction of
        // integer addition; then one million real ticks are added on top.
        t.restore(TankSnapshot {
            initial_aj: 0,
            credited_aj: per * (n - 1_000_000),
            debited_aj: 0,
        });
        for _ in 0..1_000_000 {
            t.credit(q).unwrap();
        }
        assert_eq!(t.snapshot().credited_aj, per * n);
        let expect = q * n as f64;
        assert!(
            (t.level() - expect).abs() <= expect * 1e-15,
            "{}",
            t.level()
        );
    }

    #[test]
    fn attojoule_credit_is_exact() {
        let mut t = EnergyTank::new(0.0).unwrap();
        t.credit_attojoules(123_456_789_012_345_678_901);
        t.credit_attojoules(-1);
        assert_eq!(t.snapshot().credited_aj, 123_456_789_012_345_678_900);
        assert_eq!(t.level_attojoules(), 123_456_789_012_345_678_900);
    }

    #[test]
    fn rounding_bound() {
        for &x in &[1e-18, 4.9e-19, -7.3e-10, 0.1, 1.0, -3.25, 5.0, 1e3] {
            let back = to_joules(to_attojoules(x));
            assert!(
                (back - x).abs() <= 0.5e-18 + x.abs() * 2.3e-16,
                "{x} -> {back}"
            );
        }
    }
}
