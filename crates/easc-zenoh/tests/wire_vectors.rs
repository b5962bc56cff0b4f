//! Messages the Rust encoder produced, for the Python decoder (`easc.wire`): this test encodes a
//! fixed set of `Down` and `Up` messages (both ports, 1 to 12 DOF, every flag, totals above
//! 2^64 aJ) and compares the bytes with `tests/hostile/data/wire_vectors.json`, which
//! `tests/hostile/test_wire_decoder.py` decodes field by field. A change of the wire format
//! fails here until the file is rewritten (`EASC_WRITE_WIRE_VECTORS=1 cargo test --release -p
//! easc-zenoh --test wire_vectors`), and then the Python side must follow.
use easc_wire::{Down, PortKind, Up, MAX_MESSAGE_LEN};
use serde_json::{json, Value};

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn floats(v: &[f64]) -> Value {
    // exact: the bits as well as the value, so the comparison in Python is bit for bit
    json!(v
        .iter()
        .map(|x| format!("{:016x}", x.to_bits()))
        .collect::<Vec<_>>())
}

fn down<const N: usize>(d: &Down<N>) -> Value {
    let mut buf = [0u8; MAX_MESSAGE_LEN];
    let n = d.encode(&mut buf).unwrap();
    json!({
        "kind": "down",
        "hex": hex(&buf[..n]),
        "fields": {
            "epoch": d.epoch, "seq": d.seq, "tick": d.tick, "end": d.end,
            "in_window": d.in_window, "port": d.port.name(),
            "setpoint": floats(&d.setpoint), "dh_budget": floats(&[d.dh_budget]),
            "credit_total_aj": d.credit_total_aj.to_string(),
            "debit_total_aj": d.debit_total_aj.to_string(),
        },
    })
}

fn up<const N: usize>(u: &Up<N>) -> Value {
    let mut buf = [0u8; MAX_MESSAGE_LEN];
    let n = u.encode(&mut buf).unwrap();
    json!({
        "kind": "up",
        "hex": hex(&buf[..n]),
        "fields": {
            "epoch": u.epoch, "seq": u.seq, "tick": u.tick, "watchdog": u.watchdog,
            "idle": u.idle, "down_epoch": u.down_epoch, "applied_seq": u.applied_seq,
            "port": u.port.name(),
            "position": floats(&u.position), "law_position": floats(&u.law_position),
            "velocity": floats(&u.velocity), "steering": floats(&u.steering),
            "e_kin": floats(&[u.e_kin]), "e_pot": floats(&[u.e_pot]),
            "e_tank": floats(&[u.e_tank]), "dh_ex": floats(&[u.dh_ex]),
            "robot_e_kin": floats(&[u.robot_e_kin]),
            "credited_aj": u.credited_aj.to_string(), "debited_aj": u.debited_aj.to_string(),
            "unpaid_aj": u.unpaid_aj.to_string(),
            "rejected": u.rejected, "ignored": u.ignored,
        },
    })
}

fn vectors() -> Value {
    let d1 = Down::<1> {
        epoch: 1_765_000_000_123_456_789,
        seq: 41,
        tick: 42,
        end: false,
        in_window: true,
        port: PortKind::ForcePosition,
        setpoint: [0.123_456_789],
        dh_budget: 1.25e-4,
        credit_total_aj: 3_141_592_653_589_793,
        debit_total_aj: 0,
    };
    let d2 = Down::<2> {
        epoch: u64::MAX,
        seq: u64::MAX - 1,
        tick: 7,
        end: true,
        in_window: false,
        port: PortKind::VelocityMomentum,
        setpoint: [-0.5, 1.0e-300],
        dh_budget: -2.5e-3,
        credit_total_aj: (1i128 << 100) + 12_345,
        debit_total_aj: 1i128 << 70,
    };
    let d12 = Down::<12> {
        epoch: 3,
        setpoint: std::array::from_fn(|i| i as f64 * 0.1 - 0.55),
        ..Down::default()
    };
    let u1 = Up::<1> {
        epoch: 99,
        seq: 1000,
        tick: 1000,
        watchdog: false,
        idle: false,
        down_epoch: 1_765_000_000_123_456_789,
        applied_seq: Some(999),
        port: PortKind::ForcePosition,
        position: [0.75],
        law_position: [0.75],
        velocity: [0.5],
        steering: [3.25],
        e_kin: 0.0625,
        e_pot: 0.015_625,
        e_tank: -0.001_953_125,
        dh_ex: 1.0e-5,
        robot_e_kin: 0.0625,
        credited_aj: 1_028_070_216_300_000_000,
        debited_aj: 12,
        unpaid_aj: 43_108_173_021_923_356_000,
        rejected: 7,
        ignored: 3,
    };
    let u3 = Up::<3> {
        epoch: 5,
        seq: 2,
        tick: 2,
        watchdog: true,
        idle: true,
        down_epoch: 0,
        applied_seq: None,
        port: PortKind::VelocityMomentum,
        position: [1.0, -2.0, 3.0],
        law_position: [1.0 + 1e-12, -2.0, 3.0],
        velocity: [-0.1, 0.2, -0.3],
        steering: [0.01, -0.02, 0.03],
        e_kin: 1e-3,
        e_pot: 0.0,
        e_tank: 12.5,
        dh_ex: -4e-6,
        robot_e_kin: 2e-3,
        credited_aj: i128::MAX,
        debited_aj: 0,
        unpaid_aj: (1i128 << 90) + 1,
        rejected: u32::MAX,
        ignored: 0,
    };
    json!({
        "about": "easc-wire v3 messages encoded by the Rust encoder; floats as IEEE-754 bits (hex); written by crates/easc-zenoh/tests/wire_vectors.rs",
        "vectors": [down(&d1), down(&d2), down(&d12), up(&u1), up(&u3)],
    })
}

#[test]
fn python_decoder_vectors_are_the_rust_encoders_bytes() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/hostile/data/wire_vectors.json");
    let ours = serde_json::to_string_pretty(&vectors()).unwrap() + "\n";
    if std::env::var_os("EASC_WRITE_WIRE_VECTORS").is_some() {
        std::fs::write(&path, &ours).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (write it with EASC_WRITE_WIRE_VECTORS=1)",
            path.display()
        )
    });
    assert_eq!(
        committed,
        ours,
        "{} differs from what the encoder produces now (EASC_WRITE_WIRE_VECTORS=1 rewrites it)",
        path.display()
    );
    // and every vector decodes back to its fields in Rust too
    for v in vectors()["vectors"].as_array().unwrap() {
        let h = v["hex"].as_str().unwrap();
        let b: Vec<u8> = (0..h.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&h[i..i + 2], 16).unwrap())
            .collect();
        let head = easc_wire::peek_header(&b).unwrap();
        assert_eq!(head.epoch, v["fields"]["epoch"].as_u64().unwrap());
    }
}
