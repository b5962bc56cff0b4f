//! The receiver's per-tick path allocates nothing: a counting global allocator sees zero
//! allocations over many ticks of decode + ledger offer + release (accepted, duplicate,
//! rejected and takeover paths) and of the report gate.
use easc_wire::{BudgetLedger, BudgetSender, Down, Limits, ReportGuard, Up};

#[global_allocator]
static A: easc_testing::CountingAllocator = easc_testing::CountingAllocator;

#[test]
fn ledger_and_report_gate_allocate_nothing_per_tick() {
    let mut sender = BudgetSender::new(5); // allocates its history once, before counting
    let mut ledger = BudgetLedger::new(Limits::default().max_budget_aj(), 50);
    let mut guard = ReportGuard::new(Limits::default(), 50);
    let mut buf = [0u8; Down::<1>::LEN];
    let mut ubuf = [0u8; Up::<1>::LEN];
    let mut rx = Down::<1>::default();
    let mut urx = Up::<1>::default();
    easc_testing::assert_counts();
    // this thread counts from here (the harness's threads do not)
    easc_testing::start();
    let before = easc_testing::total();
    let mut accepted = 0u64;
    for k in 0..20_000u64 {
        let mut d = Down::<1> {
            dh_budget: 0.01,
            setpoint: [0.5],
            ..Default::default()
        };
        sender.stamp_down(&mut d).unwrap();
        let n = d.encode(&mut buf).unwrap();
        rx.decode_into(&buf[..n]).unwrap();
        accepted += ledger.offer_down(k, &rx).is_ok() as u64;
        let _ = ledger.offer_down(k, &rx); // duplicate
        let _ = ledger.offer(k, 9, 1 << 40, 1 << 100, 0); // another session: busy
        let _ = ledger.release(k);
        let u = Up::<1> {
            epoch: 3,
            seq: k,
            tick: k,
            idle: false,
            down_epoch: 5,
            applied_seq: ledger.highest(),
            credited_aj: ledger.credited_aj(),
            ..Default::default()
        };
        let n = u.encode(&mut ubuf).unwrap();
        urx.decode_into(&ubuf[..n]).unwrap();
        guard.offer(k, &urx, &sender).unwrap();
        let _ = guard.offer(k, &urx, &sender); // duplicate: refused
    }
    // a takeover after silence, and its opening line
    let _ = ledger.offer(30_000, 9, 0, 1, 0).unwrap();
    let allocs = easc_testing::total() - before;
    easc_testing::stop();
    assert_eq!(allocs, 0);
    assert_eq!(accepted, 20_000);
    assert_eq!(ledger.stats().stale, 20_000);
    assert_eq!(ledger.stats().takeovers, 1);
    assert_eq!(guard.stats().accepted, 20_000);
}
