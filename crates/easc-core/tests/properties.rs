//! Property tests: energy sampling never alters signals; the tank never gains energy that was
//! not sent, and its level is initial + Σ budget − Σ exchanged exactly (in attojoules).
use easc_core::energy::{EnergySampler, EnergyTank};
use easc_core::{Force, ForcePosition, Momentum, Position, Velocity, VelocityMomentum};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    -1e3f64..1e3
}

fn maybe_bad() -> impl Strategy<Value = f64> {
    prop_oneof![8 => finite(), 1 => Just(f64::NAN), 1 => Just(f64::INFINITY), 1 => Just(f64::NEG_INFINITY)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn sampling_leaves_signals_unchanged(f in proptest::array::uniform3(maybe_bad()), x in proptest::array::uniform3(maybe_bad()), x0 in proptest::array::uniform3(finite())) {
        let (fs, xs) = (Force(f), Position(x));
        let (fc, xc) = (fs, xs);
        let mut s = EnergySampler::<ForcePosition, 3>::new(Position(x0));
        let before = s;
        match s.sample(&fs, &xs) {
            Ok(dh) => {
                let expect: f64 = (0..3).map(|i| f[i] * (x[i] - x0[i])).sum();
                prop_assert!((dh - expect).abs() <= 1e-9 * (1.0 + expect.abs()));
                prop_assert_eq!(s.previous_feedback(), &xs);
            }
            Err(_) => prop_assert_eq!(s, before),
        }
        prop_assert_eq!(fs.0.map(f64::to_bits), fc.0.map(f64::to_bits));
        prop_assert_eq!(xs.0.map(f64::to_bits), xc.0.map(f64::to_bits));
    }

    #[test]
    fn momentum_sampling_leaves_signals_unchanged(v in finite(), p in finite()) {
        let (vs, ps) = (Velocity([v]), Momentum([p]));
        let mut s = EnergySampler::<VelocityMomentum, 1>::new(Momentum([0.0]));
        let dh = s.sample(&vs, &ps).unwrap();
        prop_assert_eq!(dh, v * p);
        prop_assert_eq!((vs, ps), (Velocity([v]), Momentum([p])));
    }

    #[test]
    fn tank_ledger_is_exact(init in finite(), quanta in proptest::collection::vec((maybe_bad(), maybe_bad()), 1..200)) {
        // Independent references: the attojoule sums computed here from the accepted quanta
        // (each rounded once, half away from zero), and a plain f64 sum within its error bound.
        let aj = |x: f64| (x * 1e18).round() as i128;
        let mut t = EnergyTank::new(init).unwrap();
        let (mut credited, mut debited) = (0i128, 0i128);
        let (mut sum, mut n) = (init, 0usize);
        for (b, e) in quanta {
            let before = t;
            match t.update(b, e) {
                Ok(level) => {
                    prop_assert!(b.is_finite() && e.is_finite());
                    credited += aj(b);
                    debited += aj(e);
                    sum += b - e;
                    n += 1;
                    prop_assert_eq!(level, t.level());
                }
                Err(_) => {
                    prop_assert!(!b.is_finite() || !e.is_finite(), "a finite quantum was refused");
                    prop_assert_eq!(t, before, "a fault changed the tank");
                }
            }
        }
        let s = t.snapshot();
        prop_assert_eq!((s.credited_aj, s.debited_aj), (credited, debited));
        prop_assert_eq!(t.level_attojoules(), aj(init) + credited - debited);
        // |quanta| ≤ 1e3 J: the f64 reference sum is good to ~(n + 1)·2e3·2.2e-16 J.
        prop_assert!((t.level() - sum).abs() <= (n as f64 + 1.0) * 1e-12, "{} vs {}", t.level(), sum);
    }

    #[test]
    fn tank_never_gains_unsent_energy(quanta in proptest::collection::vec(0.0f64..1.0, 1..100)) {
        // With nothing exchanged, the level rises by exactly what was credited, never more.
        let mut t = EnergyTank::new(0.0).unwrap();
        let mut sent = 0.0;
        for q in &quanta {
            t.credit(*q).unwrap();
            sent += q;
        }
        prop_assert!((t.level() - sent).abs() <= 1e-15 * quanta.len() as f64 + 1e-18 * quanta.len() as f64);
        prop_assert!(t.level() <= sent + 0.5e-18 * quanta.len() as f64 + sent * 1e-15);
    }
}
