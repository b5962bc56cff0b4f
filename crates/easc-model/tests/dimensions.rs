//! Every dimension of easc-core's one list runs from a model file; the 7-DOF example is seven
//! decoupled axes (each axis equals a 1-DOF run with that axis's parameters); a dimension
//! outside the list is refused at its location, whatever its size.

use easc_core::{
    simulate, with_scenario, TickRecord, MAX_DIMENSION, MIN_DIMENSION, SUPPORTED_DIMENSIONS,
};
use easc_model::{load_str, Code, Span};

const EXAMPLE: &str = include_str!("../../../examples/point-mass-7dof.yaml");

/// `text` with `dimension: 7` set to `n` and every 7-value list `[a0, ..., a6]` replaced by
/// `pick(items)`.
fn rewrite(text: &str, n: usize, pick: impl Fn(&[&str]) -> String) -> String {
    let text = text.replace("dimension: 7", &format!("dimension: {n}"));
    let mut out = String::new();
    let mut rest = text.as_str();
    let mut lists = 0;
    while let Some(a) = rest.find('[') {
        let b = a + rest[a..].find(']').expect("a closed list");
        let items: Vec<&str> = rest[a + 1..b].split(',').map(str::trim).collect();
        out.push_str(&rest[..a]);
        if items.len() == 7 {
            out.push_str(&pick(&items));
            lists += 1;
        } else {
            out.push_str(&rest[a..=b]);
        }
        rest = &rest[b + 1..];
    }
    out.push_str(rest);
    assert_eq!(lists, 6, "goal, 2 x mass, 2 x damping, kinetic_mass");
    out
}

fn axis_model(i: usize) -> String {
    rewrite(EXAMPLE, 1, |items| items[i].to_string())
}

/// The example widened to `n` axes, axis `j` a copy of the example's axis `j % 7`.
fn widened(n: usize) -> String {
    rewrite(EXAMPLE, n, |items| {
        let v: Vec<&str> = (0..n).map(|j| items[j % 7]).collect();
        format!("[{}]", v.join(", "))
    })
}

fn run_1dof(text: &str) -> Vec<TickRecord<1>> {
    let m = load_str(text, "axis.yaml").unwrap_or_else(|d| panic!("{d}"));
    let easc_core::AnyScenario::D1(c) = &m.scenario else {
        panic!("1 DOF expected")
    };
    simulate(c).expect("1-DOF run").0
}

/// Every per-axis signal of `rec` axis `j` equals the 1-DOF run `one` to 1e-12, and the
/// scalar energies are the sums over the axes.
fn assert_axes_decoupled<const N: usize>(rec: &[TickRecord<N>], ones: &[Vec<TickRecord<1>>]) {
    assert_eq!(ones.len(), N);
    let close = |a: f64, b: f64, what: &str, k: usize| {
        assert!(
            (a - b).abs() <= 1e-12,
            "{what} at tick {k}: {a} vs {b} (N = {N})"
        );
    };
    for (k, r) in rec.iter().enumerate() {
        let (mut dh_ex, mut dh_budget, mut e_kin, mut e_pot, mut e_tank) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        for (j, one) in ones.iter().enumerate() {
            let o = &one[k];
            close(r.t, o.t, "t", k);
            close(r.sp[j], o.sp[0], &format!("sp[{j}]"), k);
            close(r.x[j], o.x[0], &format!("x[{j}]"), k);
            close(r.x_model[j], o.x_model[0], &format!("x_model[{j}]"), k);
            close(r.v[j], o.v[0], &format!("v[{j}]"), k);
            close(r.f[j], o.f[0], &format!("F[{j}]"), k);
            dh_ex += o.dh_ex;
            dh_budget += o.dh_budget;
            e_kin += o.e_kin;
            e_pot += o.e_pot;
            e_tank += o.e_tank;
        }
        close(r.dh_ex, dh_ex, "dH_ex", k);
        close(r.dh_budget, dh_budget, "dH_budget", k);
        close(r.e_kin, e_kin, "E_kin", k);
        close(r.e_pot, e_pot, "E_pot", k);
        close(r.e_tank, e_tank, "E_tank", k);
    }
}

#[test]
fn seven_dof_example_is_seven_independent_one_dof_runs() {
    let m = load_str(EXAMPLE, "point-mass-7dof.yaml").unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(m.scenario.dimension(), 7);
    let easc_core::AnyScenario::D7(c) = &m.scenario else {
        panic!("7 DOF expected")
    };
    // each axis its own mass and damping (and goal)
    let mut masses = c.plant.mass().to_vec();
    masses.sort_by(f64::total_cmp);
    masses.dedup();
    assert_eq!(masses.len(), 7, "{:?}", c.plant.mass());
    assert_eq!(*c.plant.mass(), [1.0, 1.5, 2.0, 2.5, 3.0, 0.5, 0.8]);
    assert_eq!(*c.plant.damping(), [1.0, 2.0, 0.5, 3.0, 1.5, 0.2, 1.0]);
    assert_eq!(
        c.easc.setpoint_computing.waypoints[0].goal,
        [1.0, -0.5, 0.3, 0.8, -0.2, 0.6, 0.1]
    );
    let (rec, summary) = simulate(c).unwrap();
    assert_eq!(rec.len(), 3001);
    let ones: Vec<_> = (0..7).map(|i| run_1dof(&axis_model(i))).collect();
    assert_axes_decoupled(&rec, &ones);
    // model = reality: the tank stays at zero while the budget flows
    assert!(summary.e_tank_max_window.abs() < 1e-9 && summary.e_tank_min_window.abs() < 1e-9);
}

#[test]
fn twelve_dof_runs_and_each_axis_is_its_one_dof_run() {
    let m = load_str(&widened(12), "d12.yaml").unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(m.scenario.dimension(), MAX_DIMENSION);
    let ones: Vec<_> = (0..7).map(|i| run_1dof(&axis_model(i))).collect();
    let ones: Vec<_> = (0..12).map(|j| ones[j % 7].clone()).collect();
    let easc_core::AnyScenario::D12(c) = &m.scenario else {
        panic!("12 DOF expected")
    };
    assert_axes_decoupled(&simulate(c).unwrap().0, &ones);
}

#[test]
fn every_listed_dimension_loads_and_runs_a_tick() {
    for &n in SUPPORTED_DIMENSIONS {
        let m = load_str(&widened(n), "dn.yaml").unwrap_or_else(|d| panic!("N = {n}: {d}"));
        assert_eq!(m.scenario.dimension(), n);
        with_scenario!(&m.scenario, c => {
            assert_eq!(c.plant.mass().len(), n);
            let mut sys = easc_core::System::new(c).unwrap();
            let mut r = TickRecord::default();
            sys.step(&mut r).unwrap();
            assert_eq!(r.t, 0.0);
        });
    }
}

/// The line and column of `dimension:`'s value in `text`.
fn dimension_span(text: &str) -> Span {
    let (i, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.starts_with("dimension:"))
        .unwrap();
    Span::new(i as u32 + 1, line.find(' ').unwrap() as u32 + 2)
}

#[test]
fn thirteen_is_refused_at_dimension_naming_it_and_the_range() {
    let text = widened(13);
    let d = load_str(&text, "d13.yaml").unwrap_err();
    assert_eq!(d.len(), 1, "{d}");
    let e = &d.errors()[0];
    assert_eq!(e.code, Code::UnsupportedDimension);
    assert_eq!(e.span, dimension_span(&text));
    assert_eq!(
        e.message,
        "`dimension` = 13 is not supported: the supported dimensions are 1 to 12"
    );
    let shown = d.to_string();
    assert!(
        shown.starts_with(&format!("d13.yaml:{}:12: error[E108]", e.span.line)),
        "{shown}"
    );
    // the checker alone (`easc check`) says the same
    let (_, d) = easc_model::check_str(&text, "d13.yaml");
    assert_eq!(
        d.errors(),
        load_str(&text, "d13.yaml").unwrap_err().errors()
    );
}

#[test]
fn any_size_of_dimension_is_refused_without_sizing_anything_by_it() {
    // a scalar would be broadcast to `dimension` values: 1e15 of them must not be allocated
    for n in [0u64, 13, 64, 1_000_000_000_000_000, i64::MAX as u64] {
        let text = EXAMPLE.replace("dimension: 7", &format!("dimension: {n}"));
        let text = rewrite(&text, 7, |items| items[0].to_string());
        let d = load_str(&text, "big.yaml").unwrap_err();
        assert_eq!(d.len(), 1, "{d}");
        let want = if n == 0 {
            Code::WrongType
        } else {
            Code::UnsupportedDimension
        };
        assert_eq!(d.errors()[0].code, want, "{d}");
        assert!(
            d.errors()[0].message.contains(&format!("= {n}")) || n == 0,
            "{d}"
        );
    }
}

#[test]
fn the_published_schema_and_the_docs_state_the_list() {
    let schema = easc_model::schema::json_schema();
    let list: Vec<serde_json::Value> = SUPPORTED_DIMENSIONS.iter().map(|&n| n.into()).collect();
    assert_eq!(
        schema["properties"]["dimension"]["enum"],
        serde_json::Value::Array(list)
    );
    let docs = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/");
    let range = easc_core::dimensions::supported_text();
    for (file, needle) in [
        ("model-language.md", format!("dimensions are {range} (")),
        ("model-language.md", format!("the simulator runs {range})")),
        ("python.md", format!("N from {range}")),
        ("../README.md", format!("any dimension from {range}")),
        (
            "distributed.md",
            format!("`N` ({MIN_DIMENSION}..={MAX_DIMENSION}:"),
        ),
    ] {
        let text = std::fs::read_to_string(format!("{docs}{file}")).unwrap();
        assert!(
            text.contains(&needle),
            "docs/{file} does not say {needle:?}"
        );
    }
}
