//! Replay: feed a recording's feedback, steering and credited budgets through a fresh
//! [`EnergyObserver`] and compare its E_tank (and ΔH_ex) with the recorded values bit for bit.

use crate::error::{Result, RuntimeError};
use crate::record::{read_recording_with, ReadLimits, Recording, TickRow};
use easc_core::energy::{EnergyObserver, EnergyTank, ObserverOutput};
use easc_core::ports::{Force, ForcePosition, Position};
use std::path::Path;

/// The outcome of a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    /// Loop ticks replayed.
    pub ticks: u64,
    /// Ticks whose replayed E_tank has the same bits as the recorded one.
    pub e_tank_matches: u64,
    /// Ticks whose replayed ΔH_ex has the same bits as the recorded one.
    pub dh_ex_matches: u64,
    /// First tick whose E_tank differs: (tick, recorded E_tank, replayed E_tank).
    pub first_mismatch: Option<(u64, f64, f64)>,
    /// First tick whose ΔH_ex differs: (tick, recorded ΔH_ex, replayed ΔH_ex).
    pub first_dh_ex_mismatch: Option<(u64, f64, f64)>,
    /// Recorded final E_tank \[J\].
    pub e_tank_recorded: f64,
    /// Replayed final E_tank \[J\].
    pub e_tank_replayed: f64,
    /// Loop ticks the run executed, from `/easc/stats` (`None` if the run did not finish).
    pub ticks_in_run: Option<u64>,
    /// Records the run dropped because its recording queue was full (from `/easc/stats`).
    pub records_dropped: u64,
    /// The file was cut short: what was lost ([`crate::record::Integrity::loss_line`]).
    pub cut: Option<String>,
    /// The run was interrupted (the `interrupted` entry of `/easc/stats`).
    pub interrupted: Option<serde_json::Value>,
}

/// What a replay concludes. The printed verdict and the exit code of `easc replay` both come
/// from here, so they always agree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Every tick the run executed is in the recording and replays bit for bit (exit 0).
    Exact,
    /// The recorded ticks replay bit for bit, but the recording lacks ticks of the run: records
    /// dropped, or the file was cut / the run did not finish (exit 1).
    Incomplete,
    /// A replayed E_tank or ΔH_ex differs from the recorded one (exit 1).
    Mismatch,
}

impl Verdict {
    /// Upper-case name as printed.
    pub const fn name(self) -> &'static str {
        match self {
            Verdict::Exact => "EXACT",
            Verdict::Incomplete => "INCOMPLETE",
            Verdict::Mismatch => "MISMATCH",
        }
    }
    /// Exit code of `easc replay`.
    pub const fn exit_code(self) -> i32 {
        match self {
            Verdict::Exact => 0,
            Verdict::Incomplete | Verdict::Mismatch => 1,
        }
    }
}

impl ReplayReport {
    /// Every replayed tick matched bit for bit.
    pub fn exact(&self) -> bool {
        self.e_tank_matches == self.ticks && self.dh_ex_matches == self.ticks
    }
    /// The recording holds every tick the run executed (none dropped, the run finished, the
    /// file's data section is whole).
    pub fn complete(&self) -> bool {
        self.records_dropped == 0 && self.ticks_in_run == Some(self.ticks) && self.cut.is_none()
    }
    /// The verdict and why.
    pub fn verdict(&self) -> (Verdict, String) {
        if !self.exact() {
            let mut why = Vec::new();
            if let Some((k, a, b)) = self.first_mismatch {
                why.push(format!(
                    "E_tank first differs at tick {k}: recorded {a} J, replayed {b} J"
                ));
            }
            if let Some((k, a, b)) = self.first_dh_ex_mismatch {
                why.push(format!(
                    "ΔH_ex first differs at tick {k}: recorded {a} J, replayed {b} J"
                ));
            }
            return (
                Verdict::Mismatch,
                format!(
                    "{} of {} ticks differ; {}",
                    self.ticks - self.e_tank_matches.min(self.dh_ex_matches),
                    self.ticks,
                    why.join("; ")
                ),
            );
        }
        if self.complete() {
            let how = match &self.interrupted {
                Some(i) => format!(
                    " (the run was interrupted by {} at tick {}; every tick it ran is here)",
                    i["signal"].as_str().unwrap_or("a signal"),
                    i["at_tick"]
                ),
                None => String::new(),
            };
            return (
                Verdict::Exact,
                format!(
                    "all {} ticks of the run reproduced bit for bit{how}",
                    self.ticks
                ),
            );
        }
        let mut why = Vec::new();
        if self.records_dropped > 0 {
            why.push(format!(
                "the run dropped {} records (recording queue full)",
                self.records_dropped
            ));
        }
        match self.ticks_in_run {
            Some(n) if n != self.ticks => why.push(format!("the run executed {n} ticks")),
            Some(_) => {}
            None => why.push("no /easc/stats: the run did not finish".to_string()),
        }
        if let Some(c) = &self.cut {
            why.push(c.clone());
        }
        (
            Verdict::Incomplete,
            format!(
                "the {} recorded ticks replay bit for bit, but the recording is incomplete: {}",
                self.ticks,
                why.join("; ")
            ),
        )
    }
    /// As JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let (v, why) = self.verdict();
        serde_json::json!({
            "verdict": v.name(),
            "reason": why,
            "exit_code": v.exit_code(),
            "ticks": self.ticks,
            "e_tank_bit_exact_ticks": self.e_tank_matches,
            "dh_ex_bit_exact_ticks": self.dh_ex_matches,
            "exact": self.exact(),
            "complete": self.complete(),
            "ticks_in_run": self.ticks_in_run,
            "records_dropped": self.records_dropped,
            "first_mismatch": self.first_mismatch.map(|(k, a, b)| serde_json::json!({"tick": k, "recorded": a, "replayed": b})),
            "first_dh_ex_mismatch": self.first_dh_ex_mismatch.map(|(k, a, b)| serde_json::json!({"tick": k, "recorded": a, "replayed": b})),
            "cut": self.cut,
            "interrupted": self.interrupted,
            "e_tank_final_recorded_J": self.e_tank_recorded,
            "e_tank_final_replayed_J": self.e_tank_replayed,
        })
    }
}

fn replay_n<const N: usize>(rec: &Recording, path: &Path) -> Result<ReplayReport> {
    let mut x0 = [0.0; N];
    x0.copy_from_slice(&rec.initial_feedback);
    let tank = EnergyTank::new(rec.tank_initial)
        .map_err(|e| RuntimeError::malformed(path, format!("run_info tank_initial: {e}")))?;
    let mut obs = EnergyObserver::<ForcePosition, N>::new(Position(x0), tank);
    // The loop controller holds zero force before its first tick.
    let mut held = Force::<N>::ZERO;
    let mut r = ReplayReport {
        ticks: 0,
        e_tank_matches: 0,
        dh_ex_matches: 0,
        first_mismatch: None,
        first_dh_ex_mismatch: None,
        cut: rec.integrity.loss_line(),
        interrupted: rec
            .stats
            .as_ref()
            .map(|s| s["extra"]["interrupted"].clone())
            .filter(|v| !v.is_null()),
        e_tank_recorded: rec
            .rows
            .last()
            .map(|r| r.e_tank)
            .unwrap_or(rec.tank_initial),
        e_tank_replayed: obs.tank.level(),
        ticks_in_run: rec
            .stats
            .as_ref()
            .and_then(|s| s["loop"]["ticks_run"].as_u64()),
        records_dropped: rec
            .stats
            .as_ref()
            .and_then(|s| s["records_dropped"].as_u64())
            .unwrap_or(0),
    };
    for row in &rec.rows {
        let mut fb = [0.0; N];
        fb.copy_from_slice(&row.feedback);
        let o = replay_tick(&mut obs, &held, &Position(fb), row).map_err(|e| {
            RuntimeError::malformed(
                path,
                format!("tick {}: recorded signals rejected: {e}", row.tick),
            )
        })?;
        r.ticks += 1;
        if o.e_tank.to_bits() == row.e_tank.to_bits() {
            r.e_tank_matches += 1;
        } else if r.first_mismatch.is_none() {
            r.first_mismatch = Some((row.tick, row.e_tank, o.e_tank));
        }
        if o.dh_ex.to_bits() == row.dh_ex.to_bits() {
            r.dh_ex_matches += 1;
        } else if r.first_dh_ex_mismatch.is_none() {
            r.first_dh_ex_mismatch = Some((row.tick, row.dh_ex, o.dh_ex));
        }
        r.e_tank_replayed = o.e_tank;
        held.0.copy_from_slice(&row.steering);
    }
    Ok(r)
}

/// One replayed tick, as the loop layer books it: `ΔH_ex` from the held steering and the
/// feedback, then the recorded budget, exactly in attojoules, with it in one ledger operation.
fn replay_tick<const N: usize>(
    obs: &mut EnergyObserver<ForcePosition, N>,
    held: &Force<N>,
    fb: &Position<N>,
    row: &TickRow,
) -> easc_core::Result<ObserverOutput> {
    let saved = obs.sampler;
    let dh_ex = obs.sampler.sample(held, fb)?;
    match obs.tank.update_exact(row.dh_budget_aj, dh_ex) {
        Ok(e_tank) => Ok(ObserverOutput {
            dh_ex,
            dh_budget: row.dh_budget,
            e_tank,
        }),
        Err(e) => {
            obs.sampler = saved;
            Err(e)
        }
    }
}

/// Replay an already-read recording.
pub fn replay_recording(rec: &Recording, path: &Path) -> Result<ReplayReport> {
    if let Some(i) = rec.first_unaccounted_gap() {
        return Err(RuntimeError::malformed(
            path,
            format!(
                "recorded loop tick #{i} (tick {}, {} releases skipped before it) does not follow {}: records were lost (records_dropped in /easc/stats: {}), the energy chain cannot be replayed past it",
                rec.rows[i].tick,
                rec.rows[i].skipped_before,
                if i == 0 {
                    "the run start (tick 0)".to_string()
                } else {
                    format!("tick {}", rec.rows[i - 1].tick)
                },
                rec.stats
                    .as_ref()
                    .map(|s| s["records_dropped"].to_string())
                    .unwrap_or_else(|| "unknown".into())
            ),
        ));
    }
    let n = rec.dof;
    easc_core::with_dimension!(n, N => replay_n::<N>(rec, path), _ => Err(RuntimeError::malformed(
        path,
        format!(
            "dof = {n}: replay supports {} degrees of freedom",
            easc_core::dimensions::supported_text()
        ),
    )))
}

/// Read `path` and replay it.
pub fn replay(path: &Path) -> Result<ReplayReport> {
    replay_with(path, &ReadLimits::default())
}

/// [`replay`] with other read limits.
pub fn replay_with(path: &Path, limits: &ReadLimits) -> Result<ReplayReport> {
    let rec = read_recording_with(path, limits)?;
    replay_recording(&rec, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{LoopRecord, McapSink, RunInfo};
    use easc_core::energy::{to_attojoules, to_joules};

    fn write(path: &Path, budgets: &[(f64, Option<i128>)], e_tank: &[f64]) {
        let info = RunInfo {
            scenario: "budget".into(),
            dof: 1,
            mode: "simulation",
            loop_period: 1e-3,
            divider: 1,
            tank_initial: 0.0,
            initial_feedback: vec![0.0],
            hardware: "test".into(),
            start_unix_ns: 0,
            settings: serde_json::Value::Null,
        };
        let mut sink = McapSink::<1>::create(path, &info).unwrap();
        for (k, ((j, aj), e)) in budgets.iter().zip(e_tank).enumerate() {
            sink.write_loop(&LoopRecord {
                tick: k as u64,
                dh_budget: *j,
                dh_budget_aj: *aj,
                e_tank: *e,
                ..LoopRecord::default()
            })
            .unwrap();
        }
        let n = budgets.len();
        sink.finish(&serde_json::json!({"loop": {"ticks_run": n}}), 0, &[])
            .unwrap();
    }

    #[test]
    fn a_budget_above_2_51_attojoules_replays_to_the_attojoule() {
        let dir = std::env::temp_dir().join(format!("easc-replay-aj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // a sum of budgets (8.25 mJ: the loop layer books several at a tick after a late
        // wake-up) whose joules round to another count
        let sum: i128 = 8_252_212_815_878_517;
        assert_eq!(to_attojoules(to_joules(sum)), sum + 1);
        // nothing exchanged (no motion): the tank holds the sum, then 1 aJ once a budget of
        // 1 aJ − sum is booked (where 1 aJ and 2 aJ are distinct joules: booking the counts
        // the joules round to would end at 2 aJ)
        let back = 1 - sum;
        let rounded = to_attojoules(to_joules(sum)) + to_attojoules(to_joules(back));
        assert_eq!(rounded, 2);
        let budgets = [(to_joules(sum), Some(sum)), (to_joules(back), Some(back))];
        let levels = [to_joules(sum), to_joules(1)];
        let path = dir.join("aj.mcap");
        write(&path, &budgets, &levels);
        let r = replay(&path).unwrap();
        assert!(r.exact() && r.complete(), "{r:?}");
        assert_eq!(r.e_tank_replayed, 1e-18);
        // joules and attojoules that do not name each other: refused, naming the topic
        let bad = dir.join("bad.mcap");
        write(&bad, &[(0.5, Some(1))], &[0.5]);
        let e = replay(&bad).unwrap_err().to_string();
        assert!(
            e.contains("/easc/energy") && e.contains("dh_budget") && e.contains("disagree"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
