//! Energy balance of the simulated plant and of the estimator's models:
//! energy in (Σ ΔH_ex = Σ F·Δx) = Δ kinetic energy + energy dissipated by friction, where the
//! dissipation ∫ b v(t)² dt is computed independently by composite Simpson quadrature of the
//! continuous-time velocity within each sample interval.
use easc_core::plant::{Integrator, MassDamper, MassDamperParams};
use easc_core::{simulate, Force, PaperScenario, ScenarioConfig};

/// ∫₀ᵀ b v(t)² dt for m v̇ = F − b v, v(0) = v0, by Simpson's rule with `n` panels.
fn dissipation(m: f64, b: f64, f: f64, v0: f64, t: f64, n: usize) -> f64 {
    let vel = |s: f64| {
        if b == 0.0 {
            v0 + f / m * s
        } else {
            f / b + (v0 - f / b) * (-b * s / m).exp()
        }
    };
    let h = t / n as f64;
    let mut acc = vel(0.0).powi(2) + vel(t).powi(2);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        acc += w * vel(i as f64 * h).powi(2);
    }
    b * acc * h / 3.0
}

#[test]
fn closed_loop_runs_balance() {
    for which in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        let cfg = ScenarioConfig::paper(which);
        let (trace, summary) = simulate(&cfg).unwrap();
        let (m, b) = (cfg.plant.mass()[0], cfg.plant.damping()[0]);
        let mut dissipated = 0.0;
        for r in &trace[..trace.len() - 1] {
            dissipated += dissipation(m, b, r.f[0], r.v[0], cfg.rates.loop_period, 16);
        }
        // Σ ΔH_ex over ticks 1..n covers the intervals 0..n−1.
        let last = trace.last().unwrap();
        let ke_end = 0.5 * m * last.v[0] * last.v[0];
        let ke_start = 0.5 * m * trace[0].v[0] * trace[0].v[0];
        let energy_in = summary.energy_exchanged;
        let balance = energy_in - (ke_end - ke_start) - dissipated;
        // Simpson error with 16 panels on these smooth exponentials is < 1e-12 J per run.
        assert!(
            balance.abs() < 1e-9,
            "{which:?}: in {energy_in} dKE {} D {dissipated} -> {balance}",
            ke_end - ke_start
        );
        assert!(dissipated > 0.5, "{which:?}: friction does work");
    }
}

#[test]
fn semi_implicit_euler_balance_error_is_first_order() {
    // The cheap model integrator violates the balance by O(T): halving T halves the error.
    let run = |t: f64| {
        let mut p = MassDamperParams::new([1.0], [1.0]);
        p.integrator = Integrator::SemiImplicitEuler;
        let mut md = MassDamper::new("model", p, t).unwrap();
        let (mut w, mut d) = (0.0, 0.0);
        let n = (1.0 / t).round() as usize;
        for k in 0..n {
            let f = Force([(k as f64 * t * 6.0).sin() * 3.0]);
            let x0 = md.position().0[0];
            let v0 = md.velocity().0[0];
            md.step(&f).unwrap();
            let v1 = md.velocity().0[0];
            w += f.0[0] * (md.position().0[0] - x0);
            d += t * 0.5 * (v0 * v0 + v1 * v1); // trapezoid of b v² with b = 1
        }
        (w - md.kinetic_energy() - d).abs()
    };
    let (e1, e2, e3) = (run(4e-3), run(2e-3), run(1e-3));
    let r1 = e1 / e2;
    let r2 = e2 / e3;
    assert!(
        (1.7..2.3).contains(&r1) && (1.7..2.3).contains(&r2),
        "{e1} {e2} {e3}"
    );
}
