//! Run `<ticks>` ticks of the Panda stack (ideal move, then holding the goal), for counting
//! instructions per tick (bench/arm_tick_instructions.sh).
//!
//!     cargo run --release --features easc-mujoco/mujoco --example arm_ticks -- <ticks>
use easc_core::TickRecord;
use easc_mujoco::stack::JointMove;
use easc_mujoco::Reality;
use std::process::ExitCode;

fn main() -> ExitCode {
    let ticks: u64 = match std::env::args().nth(1).map(|a| a.parse()) {
        Some(Ok(n)) if n <= 100_000_000 => n,
        _ => {
            eprintln!("usage: arm_ticks <ticks, 0 to 1e8>");
            return ExitCode::from(2);
        }
    };
    let mv = JointMove {
        settle: 1e5,
        ..JointMove::panda(Reality::nominal())
    };
    let mut sys = match mv.system() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("arm_ticks: {e}");
            return ExitCode::from(1);
        }
    };
    let mut rec = TickRecord::default();
    for _ in 0..ticks {
        if let Err(e) = sys.step(&mut rec) {
            eprintln!("arm_ticks: {e}");
            return ExitCode::from(1);
        }
    }
    println!("{} ticks, E_tank {} J", sys.ticks(), rec.e_tank);
    ExitCode::SUCCESS
}
