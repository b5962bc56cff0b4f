use crate::error::{Error, Result};
use crate::limits::{LEDGER, LEDGER_MAX_AJ, TANK_INITIAL};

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
/// - `level = initial + credited − debited` holds exactly in attojoules at all times (a property
///   test checks it).
///
/// **Range.** The initial level, Σ credited, Σ debited and the level are each kept within
/// ±[`LEDGER_MAX_J`](crate::limits::LEDGER_MAX_J) (5·10¹⁹ J), so no sum can overflow an `i128`
/// (see [`limits`](crate::limits)); every operation is checked. The initial level must lie in
/// [`TANK_INITIAL`](crate::limits::TANK_INITIAL) (refused otherwise).
///
/// **Faults.** What each input does when it does not fit:
///
/// - a non-finite quantum is refused with [`Error::NonFiniteEnergy`] and the tank is unchanged;
/// - a finite quantum whose result would leave the range (one huge quantum, or a sum that grows
///   past the bound) **saturates**: the part that fits is booked, exactly, so the identity above
///   still holds, and a [`TankFault`] is latched with the index of the first such operation and a
///   count. From then on the tank **stops crediting**: budget quanta are dropped (and counted),
///   exchanged energy is still debited (saturating), so the level can only fall — the safe side
///   for an energy-aware controller. The fault stays until [`reset`](Self::reset).
///
/// Nothing here wraps or panics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnergyTank {
    initial: i128,
    credited: i128,
    debited: i128,
    level: i128,
    /// Operations booked before the current fast-path grant (see [`operations`](Self::operations)).
    ops: u64,
    /// Fast-path operations left before the ledger must be checked again (see `headroom`).
    safe_ops: u64,
    /// `safe_ops` when it was granted: the fast path counts operations by counting it down.
    granted: u64,
    fault: Option<TankFault>,
}

/// A latched ledger fault: a result left the ledger's range and was saturated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TankFault {
    /// Index (from 0) of the ledger operation that first saturated. In a
    /// [`System`](crate::System) and a loop controller there is one operation per tick, so
    /// this is the tick index.
    pub first_op: u64,
    /// Operations affected so far: saturated, or (after the fault) with a budget dropped.
    pub count: u64,
}

impl TankFault {
    /// Time of the first saturated operation [s] in a ledger of one operation per tick of
    /// `period` (tick 0 at t = 0).
    pub fn at(&self, period: f64) -> f64 {
        self.first_op as f64 * period
    }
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

/// Largest |attojoules| a conversion returns: above the ledger bound, so any such quantum
/// saturates the ledger, and small enough that adding it to a sum within the bound cannot
/// overflow an `i128`.
const CONVERT_MAX_AJ: f64 = 1e38;
const MAX: i128 = LEDGER_MAX_AJ;

/// Quanta below this many attojoules (2^62, 4.6 J) take the conversion's fast path.
const SMALL_AJ: f64 = 4.611_686_018_427_388e18;

/// Round an attojoule value below [`SMALL_AJ`] half away from zero.
///
/// # Safety
///
/// `|a| < SMALL_AJ` (2^62), which every caller has just tested (so `a` is not NaN and its
/// truncation fits an `i64`: the conversion needs none of the saturation `as` adds).
#[inline(always)]
unsafe fn round_small(a: f64) -> i128 {
    debug_assert!(a.abs() < SMALL_AJ);
    // `a + 0.5` would round twice (wrong above 2^52 aJ and for 0.5 − ulp). Exactly: with
    // `a = i + f`, `i = trunc(a)` and `f` of a's sign in (−1, 1), `2a` is exact and
    // `trunc(2a) = 2i + trunc(2f)`, where `trunc(2f)` is 1 for f ≥ 0.5, −1 for f ≤ −0.5 and 0
    // otherwise: the rounding step. So the rounded value is `trunc(2a) − trunc(a)`: two
    // independent conversions, a short chain on the tick's energy path.
    // SAFETY: |a| < 2^62 (the caller's contract): finite, and a and 2a in range of an i64.
    let i: i64 = unsafe { a.to_int_unchecked() };
    let twice: i64 = unsafe { (a + a).to_int_unchecked() };
    (twice - i) as i128
}

/// Whether an attojoule count lies strictly within ±[`SMALL_AJ`] (2^62), as
/// `unsigned_abs() < 2^62` with fewer 128-bit operations: `x + 2^62 − 1` lies in
/// `[0, 2^63 − 1)` (one wide add and one wide compare; the add cannot wrap into that interval).
#[inline(always)]
fn small_aj(x: i128) -> bool {
    (x.wrapping_add((1 << 62) - 1) as u128) < (1u128 << 63) - 1
}

/// `a + b`, saturating at the ends of the `i128` range, with the common case (no overflow) a
/// plain add and one branch (`saturating_add` selects both results every time).
#[inline(always)]
pub(crate) fn sat_add(a: i128, b: i128) -> i128 {
    match a.checked_add(b) {
        Some(x) => x,
        None => sat_add_overflow(b),
    }
}

/// The overflowed case of [`sat_add`]: the sum left the range on the side of `b`'s sign.
#[cold]
#[inline(never)]
fn sat_add_overflow(b: i128) -> i128 {
    if b < 0 {
        i128::MIN
    } else {
        i128::MAX
    }
}

/// Whether `x` is finite, in two floating-point instructions: `x − x` is +0 for every finite
/// `x` and NaN for ±∞ and NaN (`f64::is_finite` compiles to integer masks and compares).
#[inline(always)]
#[allow(clippy::eq_op)] // `x − x` is the test itself (NaN for ±∞ and NaN)
pub(crate) fn finite(x: f64) -> bool {
    x - x == 0.0
}

/// Round joules to attojoules (half away from zero). The caller guarantees finiteness; a
/// finite value beyond ±1e20 J is clamped to ±1e38 aJ (outside the ledger's range, so the
/// ledger saturates on it instead of taking a wrong value).
#[inline(always)]
pub fn to_attojoules(j: f64) -> i128 {
    let a = j * ATTOJOULES_PER_JOULE;
    // Fast path: |a| < 2^62 fits an i64 (|ΔH| < 4.6 J per tick).
    if a.abs() < SMALL_AJ {
        // SAFETY: |a| < SMALL_AJ, just tested.
        unsafe { round_small(a) }
    } else {
        // `as` saturates and maps NaN to 0; the clamp makes the bound explicit.
        a.round().clamp(-CONVERT_MAX_AJ, CONVERT_MAX_AJ) as i128
    }
}

/// Attojoules to joules.
#[inline(always)]
pub fn to_joules(aj: i128) -> f64 {
    let small = aj as i64;
    if small as i128 == aj {
        small as f64 / ATTOJOULES_PER_JOULE
    } else {
        to_joules_wide(aj)
    }
}

/// The rare wide case of [`to_joules`], kept out of line so that the common one does not pay
/// for a 128-bit conversion the compiler would otherwise compute on both branches.
#[cold]
#[inline(never)]
fn to_joules_wide(aj: i128) -> f64 {
    aj as f64 / ATTOJOULES_PER_JOULE
}

#[inline(always)]
fn in_range(x: i128) -> bool {
    x.unsigned_abs() <= MAX as u128
}

/// `a + b` if the result is within the ledger's range.
#[inline(always)]
fn add_in_range(a: i128, b: i128) -> Option<i128> {
    a.checked_add(b).filter(|x| in_range(*x))
}

fn clamp(x: i128) -> i128 {
    x.clamp(-MAX, MAX)
}

impl EnergyTank {
    /// A tank holding `initial` joules; `initial` must lie in
    /// [`TANK_INITIAL`](crate::limits::TANK_INITIAL) (the error names `tank.initial` and the
    /// range).
    pub fn new(initial: f64) -> Result<Self> {
        if !initial.is_finite() {
            return Err(Error::InvalidParameter {
                name: "tank.initial".into(),
                value: format!("{initial}"),
                expected: "a finite energy [J]",
                param: None,
            });
        }
        TANK_INITIAL.check(|| "tank.initial".into(), initial)?;
        let aj = to_attojoules(initial);
        let mut t = Self {
            initial: aj,
            credited: 0,
            debited: 0,
            level: aj,
            ops: 0,
            safe_ops: 0,
            granted: 0,
            fault: None,
        };
        t.grant();
        Ok(t)
    }

    /// One tick of eq. 5. Returns the new level in joules.
    ///
    /// Non-finite quanta are refused (nothing changes); a result out of range saturates and
    /// latches the fault (see the type's docs).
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
        let (b, e) = (
            budget * ATTOJOULES_PER_JOULE,
            exchanged * ATTOJOULES_PER_JOULE,
        );
        // The fast path: both quanta below 2^62 aJ (4.6 J) and the ledger at least
        // `safe_ops` such steps from every bound (see `headroom`), so plain sums cannot leave
        // the range: no check beyond one counter. Everything else takes the checked path.
        if self.safe_ops != 0 && b.abs() < SMALL_AJ && e.abs() < SMALL_AJ {
            self.safe_ops -= 1;
            // SAFETY: |b|, |e| < SMALL_AJ, just tested.
            self.credited += unsafe { round_small(b) };
            self.debited += unsafe { round_small(e) };
            self.level = self.initial + self.credited - self.debited;
            return Ok(to_joules(self.level));
        }
        Ok(self.book(to_attojoules(budget), to_attojoules(exchanged)))
    }

    /// One tick of eq. 5 with the budget given exactly in attojoules (as the loop layer
    /// receives it, [`Down::budget_aj`](crate::layers::Down::budget_aj)) and the exchanged
    /// energy in joules. Same checks, fault rules and fast path as [`update`](Self::update):
    /// `update_exact(to_attojoules(b), e)` books exactly what `update(b, e)` books.
    #[inline(always)]
    pub fn update_exact(&mut self, budget_aj: i128, exchanged: f64) -> Result<f64> {
        let e = exchanged * ATTOJOULES_PER_JOULE;
        // `|e| < SMALL_AJ` is false for a NaN or infinite `exchanged`: the fast path needs no
        // separate finiteness test, the refusal below comes before anything is booked
        if self.safe_ops != 0 && small_aj(budget_aj) && e.abs() < SMALL_AJ {
            self.safe_ops -= 1;
            // SAFETY: |e| < SMALL_AJ, just tested.
            let d = unsafe { round_small(e) };
            self.credited += budget_aj;
            self.debited += d;
            // the level is always initial + credited − debited (exact within the headroom)
            self.level += budget_aj - d;
            return Ok(to_joules(self.level));
        }
        if !finite(exchanged) {
            return Err(Error::NonFiniteEnergy {
                component: "energy tank",
                what: "dH_ex",
                value: exchanged,
            });
        }
        Ok(self.book(budget_aj, to_attojoules(exchanged)))
    }

    /// Settle the operation count and grant the fast path what the ledger has room for.
    fn grant(&mut self) {
        self.ops = self.operations();
        self.safe_ops = self.headroom();
        self.granted = self.safe_ops;
    }

    /// How many fast-path operations (each moving Σ credited and Σ debited by less than 2^62 aJ,
    /// so the level by less than 2^63 aJ) the ledger can take before any term could reach the
    /// bound; 0 once faulted (every operation is then checked).
    fn headroom(&self) -> u64 {
        if self.fault.is_some() {
            return 0;
        }
        let worst = self
            .credited
            .unsigned_abs()
            .max(self.debited.unsigned_abs())
            .max(self.level.unsigned_abs());
        // the invariant keeps every term within ±MAX
        let room = (MAX as u128).saturating_sub(worst) >> 63;
        room.min(u64::MAX as u128 >> 1) as u64
    }

    /// Book one operation in attojoules, checked; out of range goes to
    /// [`saturate`](Self::saturate).
    // out of line: taken once per `headroom` fast operations (and on every operation once
    // faulted), so that the fast path inlines into a host's tick on its own
    #[cold]
    #[inline(never)]
    fn book(&mut self, budget: i128, exchanged: i128) -> f64 {
        let op = self.operations();
        self.ops = op.saturating_add(1);
        self.safe_ops = 0;
        self.granted = 0;
        if self.fault.is_none() {
            if let (Some(c), Some(d)) = (
                add_in_range(self.credited, budget),
                add_in_range(self.debited, exchanged),
            ) {
                // |initial|, |c|, |d| ≤ MAX and 3·MAX < i128::MAX: the sum is exact.
                if let Some(level) = self
                    .initial
                    .checked_add(c)
                    .and_then(|x| x.checked_sub(d))
                    .filter(|x| in_range(*x))
                {
                    self.credited = c;
                    self.debited = d;
                    self.level = level;
                    self.grant();
                    return to_joules(level);
                }
            }
        }
        let l = self.saturate(budget, exchanged, op);
        self.grant();
        l
    }

    /// The slow path: book the part of the operation that fits, latch the fault; once faulted,
    /// drop budget. The booked state lies between the state before and the one asked for.
    #[cold]
    #[inline(never)]
    fn saturate(&mut self, budget: i128, exchanged: i128, op: u64) -> f64 {
        let faulted = self.fault.is_some();
        // each sum clamped to its bound (saturating: no overflow whatever the inputs)
        let want_c = if faulted {
            self.credited
        } else {
            self.credited.saturating_add(budget)
        };
        let want_d = self.debited.saturating_add(exchanged);
        let (mut c, mut d) = (clamp(want_c), clamp(want_d));
        // then the level: every term is within ±MAX, so these sums are exact
        let level = self.initial + c - d;
        if level > MAX {
            // too much energy in: cut the new credit first, then the energy returned (ΔH_ex < 0)
            let mut excess = level - MAX;
            let cut = excess.min((c - self.credited).max(0));
            c -= cut;
            excess -= cut;
            d += excess;
        } else if level < -MAX {
            // too much energy out: cut the new debit first, then the negative budget
            let mut deficit = -MAX - level;
            let cut = deficit.min((d - self.debited).max(0));
            d -= cut;
            deficit -= cut;
            c += deficit;
        }
        let affected = c != want_c || d != want_d || (faulted && budget != 0);
        self.credited = c;
        self.debited = d;
        self.level = self.initial + c - d;
        if affected {
            let f = self.fault.get_or_insert(TankFault {
                first_op: op,
                count: 0,
            });
            f.count = f.count.saturating_add(1);
        }
        to_joules(self.level)
    }

    /// Credit a budget quantum only (the distributed runtime credits budgets as they arrive).
    #[inline]
    pub fn credit(&mut self, budget: f64) -> Result<f64> {
        self.update(budget, 0.0)
    }

    /// Credit an exact number of attojoules (a distributed runtime forwarding an integer ledger
    /// credits what was sent, to the attojoule, with no float round trip). Checked like
    /// [`update`](Self::update): a result out of range saturates and latches the fault.
    #[inline]
    pub fn credit_attojoules(&mut self, aj: i128) -> f64 {
        self.book(aj, 0)
    }

    /// Debit an exchanged quantum only.
    #[inline]
    pub fn debit(&mut self, exchanged: f64) -> Result<f64> {
        self.update(0.0, exchanged)
    }

    /// Current level `E_tank` [J].
    #[inline]
    pub fn level(&self) -> f64 {
        to_joules(self.level)
    }

    /// Current level in attojoules (exact).
    #[inline]
    pub fn level_attojoules(&self) -> i128 {
        self.level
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

    /// Σ ΔH_budget credited so far, exactly [aJ].
    pub fn credited_attojoules(&self) -> i128 {
        self.credited
    }

    /// Σ ΔH_ex debited so far, exactly [aJ].
    pub fn debited_attojoules(&self) -> i128 {
        self.debited
    }

    /// The latched fault, if a result ever left the ledger's range.
    #[inline]
    pub fn fault(&self) -> Option<TankFault> {
        self.fault
    }

    /// Ledger operations booked so far (one per tick in a loop controller).
    pub fn operations(&self) -> u64 {
        // the fast path counts down `safe_ops` from `granted` instead of counting up
        self.ops.saturating_add(self.granted - self.safe_ops)
    }

    /// The ledger, exact.
    pub fn snapshot(&self) -> TankSnapshot {
        TankSnapshot {
            initial_aj: self.initial,
            credited_aj: self.credited,
            debited_aj: self.debited,
        }
    }

    /// Restore a ledger saved with [`snapshot`](Self::snapshot). A snapshot that does not fit
    /// the ledger's range (a forged or corrupted one) is refused with
    /// [`Error::OutOfRange`] and the tank is unchanged.
    pub fn restore(&mut self, s: TankSnapshot) -> Result<()> {
        let bad = |name: &'static str, aj: i128| Error::OutOfRange {
            name: name.into(),
            value: aj as f64 / ATTOJOULES_PER_JOULE,
            limit: &LEDGER,
            param: None,
        };
        if !in_range(s.initial_aj) {
            return Err(bad("tank.initial", s.initial_aj));
        }
        if !in_range(s.credited_aj) {
            return Err(bad("tank.credited", s.credited_aj));
        }
        if !in_range(s.debited_aj) {
            return Err(bad("tank.debited", s.debited_aj));
        }
        // each term is within ±MAX: exact
        let level = s.initial_aj + s.credited_aj - s.debited_aj;
        if !in_range(level) {
            return Err(bad("tank.level", level));
        }
        self.initial = s.initial_aj;
        self.credited = s.credited_aj;
        self.debited = s.debited_aj;
        self.level = level;
        self.grant();
        Ok(())
    }

    /// Back to the initial level with empty sums; clears the fault and the operation count.
    pub fn reset(&mut self) {
        self.credited = 0;
        self.debited = 0;
        self.level = self.initial;
        self.ops = 0;
        self.safe_ops = 0;
        self.granted = 0;
        self.fault = None;
        self.grant();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_helpers_agree_with_the_std_forms() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for x in specials {
            assert_eq!(finite(x), x.is_finite(), "{x}");
        }
        for (a, b) in [
            (1, 2),
            (-5, 3),
            (i128::MAX, 1),
            (i128::MAX - 1, 1),
            (i128::MIN, -1),
            (i128::MIN + 1, -1),
            (i128::MAX, i128::MAX),
            (i128::MIN, i128::MIN),
            (i128::MAX, i128::MIN),
        ] {
            assert_eq!(sat_add(a, b), a.saturating_add(b), "{a} + {b}");
        }
        for x in [
            0,
            1,
            -1,
            (1 << 62) - 1,
            1 << 62,
            -(1 << 62) + 1,
            -(1 << 62),
            i64::MAX as i128,
            i64::MIN as i128,
            1 << 64,
            -(1 << 64),
            i128::MAX,
            i128::MIN,
        ] {
            assert_eq!(small_aj(x), x.unsigned_abs() < SMALL_AJ as u128, "{x}");
        }
        // the unchecked rounding against f64::round (half away from zero) over the fast range
        let mut cases = vec![
            0.0,
            -0.0,
            0.49999999999999994,
            -0.49999999999999994,
            0.5,
            -0.5,
            1.5,
            -2.5,
            4.5e15 + 0.5,
            4.6e18,
            -4.6e18,
        ];
        let mut a = 0.37_f64;
        for _ in 0..2000 {
            // magnitudes from 0.4 to 4.6e18 aJ, both signs, and their halves
            a = (a * 1.021).min(4.6e18);
            cases.extend([a, -a, a.trunc() + 0.5, -(a.trunc() + 0.5)]);
        }
        for a in cases {
            if a.abs() < SMALL_AJ {
                assert_eq!(unsafe { round_small(a) }, a.round() as i128, "{a}");
            }
        }
    }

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
        })
        .unwrap();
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
