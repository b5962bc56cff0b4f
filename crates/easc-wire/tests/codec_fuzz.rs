//! Randomised tests of the decoder: round trips, arbitrary bytes, mutations, truncation,
//! extension, wrong versions. A rejected message must leave the decoder's output untouched.

use easc_wire::{crc::crc32, peek_header, Down, Limits, PortKind, Up, WireError, MAX_MESSAGE_LEN};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..1e3f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        -1e300..1e300f64
    ]
}

prop_compose! {
    fn down3()(epoch in 1u64.., seq in any::<u64>(), tick in any::<u64>(), end in any::<bool>(),
               in_window in any::<bool>(), sp in prop::array::uniform3(finite()), b in finite(),
               ct in 0i128.., dt in 0i128.., vm in any::<bool>()) -> Down<3> {
        Down { epoch, seq, tick, end, in_window, port: port(vm), setpoint: sp, dh_budget: b,
               credit_total_aj: ct, debit_total_aj: dt }
    }
}

prop_compose! {
    fn up2()(epoch in 1u64.., seq in any::<u64>(), tick in any::<u64>(), watchdog in any::<bool>(),
             idle in any::<bool>(), down_epoch in any::<u64>(), applied in any::<Option<u64>>(),
             x in prop::array::uniform2(finite()), xl in prop::array::uniform2(finite()),
             v in prop::array::uniform2(finite()),
             f in prop::array::uniform2(finite()), e in prop::array::uniform5(finite()),
             c in 0i128.., d in 0i128.., w in 0i128.., rejected in any::<u32>(),
             ignored in any::<u32>(), vm in any::<bool>()) -> Up<2> {
        Up { epoch, seq, tick, watchdog, idle, down_epoch, applied_seq: applied, port: port(vm),
             position: x, law_position: xl, velocity: v, steering: f, e_kin: e[0], e_pot: e[1], e_tank: e[2],
             dh_ex: e[3], robot_e_kin: e[4], credited_aj: c, debited_aj: d, unpaid_aj: w, rejected,
             ignored }
    }
}

fn port(velocity_momentum: bool) -> PortKind {
    if velocity_momentum {
        PortKind::VelocityMomentum
    } else {
        PortKind::ForcePosition
    }
}

fn sentinel() -> Down<3> {
    Down {
        epoch: 99,
        seq: 1,
        tick: 2,
        setpoint: [9.0; 3],
        dh_budget: 0.5,
        ..Default::default()
    }
}

/// Re-seal a mutated message with a valid CRC, so the checks behind the checksum are reached.
fn reseal(buf: &mut [u8]) {
    let n = buf.len();
    let c = crc32(&buf[..n - 4]);
    buf[n - 4..].copy_from_slice(&c.to_le_bytes());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn down_round_trip(d in down3()) {
        let mut buf = [0u8; MAX_MESSAGE_LEN];
        let n = d.encode(&mut buf).unwrap();
        prop_assert_eq!(n, Down::<3>::LEN);
        let back = Down::<3>::decode(&buf[..n]).unwrap();
        // bit-exact floats (-0.0 included)
        prop_assert_eq!(back.setpoint.map(f64::to_bits), d.setpoint.map(f64::to_bits));
        prop_assert_eq!(back, d);
    }

    #[test]
    fn up_round_trip(u in up2()) {
        let mut buf = [0u8; MAX_MESSAGE_LEN];
        let n = u.encode(&mut buf).unwrap();
        prop_assert_eq!(Up::<2>::decode(&buf[..n]).unwrap(), u);
    }

    #[test]
    fn arbitrary_bytes_never_panic_and_leave_output(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let mut out = sentinel();
        if out.decode_into(&bytes).is_err() {
            prop_assert_eq!(out, sentinel());
        }
        let mut up = Up::<3>::default();
        let before = up;
        if up.decode_into(&bytes).is_err() {
            prop_assert_eq!(up, before);
        }
        let _ = peek_header(&bytes);
    }

    /// Any change of 1 to 3 bytes of a valid message is caught (CRC-32 detects every burst of
    /// up to 32 bits, and every 1-, 2- and 3-bit error at these lengths).
    #[test]
    fn mutations_are_rejected(d in down3(), idx in prop::collection::vec((0usize..Down::<3>::LEN, 1u8..=255), 1..=3)) {
        let mut buf = [0u8; Down::<3>::LEN];
        d.encode(&mut buf).unwrap();
        let orig = buf;
        for (i, x) in &idx { buf[*i] ^= *x; }
        prop_assume!(buf != orig);
        let mut out = sentinel();
        let adjacent = idx.iter().map(|p| p.0).max().unwrap() - idx.iter().map(|p| p.0).min().unwrap() < 4;
        match out.decode_into(&buf) {
            Ok(()) => prop_assert!(!adjacent, "a burst within 4 bytes got through: {:?}", idx),
            Err(_) => prop_assert_eq!(out, sentinel()),
        }
    }

    #[test]
    fn truncation_and_extension_are_rejected(d in down3(), cut in 0usize..Down::<3>::LEN, extra in prop::collection::vec(any::<u8>(), 1..300)) {
        let mut buf = [0u8; Down::<3>::LEN];
        d.encode(&mut buf).unwrap();
        let e = Down::<3>::decode(&buf[..cut]).unwrap_err();
        prop_assert!(matches!(e, WireError::Truncated { .. }), "{e}");
        let mut long = buf.to_vec();
        long.extend_from_slice(&extra);
        let e = Down::<3>::decode(&long).unwrap_err();
        prop_assert!(matches!(e.kind(), "length_mismatch" | "oversized"), "{e}");
    }

    /// Non-finite numbers behind a valid checksum are still rejected, naming the field.
    #[test]
    fn non_finite_behind_valid_crc(d in down3(), which in 0usize..4, bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let mut buf = [0u8; Down::<3>::LEN];
        d.encode(&mut buf).unwrap();
        let at = 32 + 8 * which;
        buf[at..at + 8].copy_from_slice(&bad.to_le_bytes());
        reseal(&mut buf);
        let mut out = sentinel();
        let e = out.decode_into(&buf).unwrap_err();
        prop_assert_eq!(e.kind(), "non_finite");
        let field = if which < 3 { "setpoint" } else { "dh_budget" };
        let ok = matches!(e, WireError::NonFinite { field: f, .. } if f == field);
        prop_assert!(ok, "wrong field in {}", e);
        prop_assert_eq!(out, sentinel());
    }

    /// Setpoints and budgets beyond the limits are rejected by the range check.
    #[test]
    fn range_checks(sp in -2e3..2e3f64, b in -3.0..3.0f64) {
        let lim = Limits { max_position: 1e3, max_budget: 1.0, max_force: 10.0, max_velocity: 5.0,
                           max_unpaid: 1.0 };
        let d = Down::<1> { setpoint: [sp], dh_budget: b, ..Default::default() };
        let ok = sp.abs() <= 1e3 && b.abs() <= 1.0;
        prop_assert_eq!(lim.check_down(&d).is_ok(), ok);
        if let Err(e) = lim.check_down(&d) { prop_assert_eq!(e.kind(), "out_of_range"); }
    }
}

#[test]
fn wrong_version_magic_kind_dof_flags() {
    let d = Down::<1> {
        setpoint: [0.25],
        dh_budget: 0.01,
        ..Default::default()
    };
    let mut buf = [0u8; Down::<1>::LEN];
    d.encode(&mut buf).unwrap();
    let case = |i: usize, v: u8| {
        let mut b = buf;
        b[i] = v;
        reseal(&mut b);
        Down::<1>::decode(&b).unwrap_err()
    };
    assert_eq!(case(2, 4).kind(), "unsupported_version");
    // peers of the previous versions (no causality bit; no `unpaid_aj`: another up layout)
    // are named
    for old in [1, 2] {
        assert!(matches!(
            case(2, old),
            WireError::UnsupportedVersion {
                expected: 3,
                got
            } if got == old
        ));
    }
    assert_eq!(case(0, b'X').kind(), "bad_magic");
    assert_eq!(case(3, 2).kind(), "length_mismatch"); // an up header with a down's length
    assert_eq!(case(3, 7).kind(), "wrong_kind");
    assert_eq!(case(4, 0).kind(), "dof_mismatch");
    // beyond the largest dimension easc runs: refused as such; within it, the length is wrong
    assert_eq!(
        case(4, (easc_wire::MAX_DOF + 1) as u8).kind(),
        "dof_mismatch"
    );
    assert_eq!(case(4, easc_wire::MAX_DOF as u8).kind(), "length_mismatch");
    assert_eq!(case(5, 0x40).kind(), "unknown_flags");
    assert_eq!(case(5, 0x04).kind(), "unknown_flags");
    // epoch 0 behind a valid CRC
    let mut b = buf;
    b[8..16].copy_from_slice(&0u64.to_le_bytes());
    reseal(&mut b);
    assert_eq!(Down::<1>::decode(&b).unwrap_err().kind(), "zero_epoch");
    // a valid 1-DOF message offered to a 2-DOF decoder
    assert!(matches!(
        Down::<2>::decode(&buf).unwrap_err(),
        WireError::DofMismatch {
            expected: 2,
            got: 1
        }
    ));
    // an up decoder refuses a down
    assert!(matches!(
        Up::<1>::decode(&buf).unwrap_err(),
        WireError::WrongKind {
            expected: 2,
            got: 1
        }
    ));
    // a corrupted byte without reseal: checksum
    let mut b = buf;
    b[40] ^= 1;
    assert!(matches!(
        Down::<1>::decode(&b).unwrap_err(),
        WireError::Checksum { .. }
    ));
    // negative totals behind a valid CRC
    let mut b = buf;
    b[48..64].copy_from_slice(&(-1i128).to_le_bytes());
    reseal(&mut b);
    assert_eq!(Down::<1>::decode(&b).unwrap_err().kind(), "negative_total");
    // oversized
    assert_eq!(
        Down::<1>::decode(&[0u8; MAX_MESSAGE_LEN + 1])
            .unwrap_err()
            .kind(),
        "oversized"
    );
}

#[test]
fn golden_layout() {
    // The layout of the module documentation, byte by byte (an independent reference).
    let d = Down::<1> {
        epoch: 0x0102030405060708,
        seq: 5,
        tick: 6,
        end: true,
        in_window: true,
        port: PortKind::VelocityMomentum,
        setpoint: [1.5],
        dh_budget: -0.25,
        credit_total_aj: 1000,
        debit_total_aj: 2,
    };
    let mut b = [0u8; 84];
    assert_eq!(d.encode(&mut b).unwrap(), 84);
    assert_eq!(&b[0..8], &[0x45, 0x53, 3, 1, 1, 0b1000_0011, 84, 0]);
    assert_eq!(&b[8..16], &[8, 7, 6, 5, 4, 3, 2, 1]);
    assert_eq!(u64::from_le_bytes(b[16..24].try_into().unwrap()), 5);
    assert_eq!(u64::from_le_bytes(b[24..32].try_into().unwrap()), 6);
    assert_eq!(f64::from_le_bytes(b[32..40].try_into().unwrap()), 1.5);
    assert_eq!(f64::from_le_bytes(b[40..48].try_into().unwrap()), -0.25);
    assert_eq!(i128::from_le_bytes(b[48..64].try_into().unwrap()), 1000);
    assert_eq!(i128::from_le_bytes(b[64..80].try_into().unwrap()), 2);
    assert_eq!(
        u32::from_le_bytes(b[80..84].try_into().unwrap()),
        crc32(&b[..80])
    );
    assert_eq!(Up::<1>::LEN, 180);
    assert_eq!(Up::<6>::LEN, 340);
    // the up body, field by field
    let u = Up::<1> {
        epoch: 3,
        seq: 4,
        tick: 5,
        watchdog: true,
        idle: false,
        down_epoch: 9,
        applied_seq: Some(7),
        port: PortKind::VelocityMomentum,
        position: [0.5],
        law_position: [0.75],
        velocity: [0.25],
        steering: [-2.0],
        e_kin: 1.0,
        e_pot: 2.0,
        e_tank: -3.0,
        dh_ex: 4.0,
        robot_e_kin: 5.0,
        credited_aj: 11,
        debited_aj: 12,
        unpaid_aj: 15,
        rejected: 13,
        ignored: 14,
    };
    let mut b = [0u8; 180];
    assert_eq!(u.encode(&mut b).unwrap(), 180);
    assert_eq!(&b[0..8], &[0x45, 0x53, 3, 2, 1, 0b1000_0101, 180, 0]);
    let f = |at: usize| f64::from_le_bytes(b[at..at + 8].try_into().unwrap());
    assert_eq!(u64::from_le_bytes(b[32..40].try_into().unwrap()), 9);
    assert_eq!(u64::from_le_bytes(b[40..48].try_into().unwrap()), 7);
    let floats: Vec<f64> = (48..120).step_by(8).map(f).collect();
    assert_eq!(floats, [0.5, 0.75, 0.25, -2.0, 1.0, 2.0, -3.0, 4.0, 5.0]);
    assert_eq!(i128::from_le_bytes(b[120..136].try_into().unwrap()), 11);
    assert_eq!(i128::from_le_bytes(b[136..152].try_into().unwrap()), 12);
    assert_eq!(i128::from_le_bytes(b[152..168].try_into().unwrap()), 15);
    assert_eq!(u32::from_le_bytes(b[168..172].try_into().unwrap()), 13);
    assert_eq!(u32::from_le_bytes(b[172..176].try_into().unwrap()), 14);
    assert_eq!(
        u32::from_le_bytes(b[176..180].try_into().unwrap()),
        crc32(&b[..176])
    );
    assert_eq!(Up::<1>::decode(&b).unwrap(), u);
}

#[test]
fn a_peer_of_the_other_causality_is_refused_not_misread() {
    let d = Down::<2> {
        setpoint: [0.1, 0.2],
        dh_budget: 0.01,
        port: PortKind::VelocityMomentum,
        ..Default::default()
    };
    let mut buf = [0u8; Down::<2>::LEN];
    d.encode(&mut buf).unwrap();
    let mut out = Down::<2>::default();
    let e = out.decode_on(&buf, PortKind::ForcePosition).unwrap_err();
    assert_eq!(e.kind(), "port_mismatch");
    let msg = e.to_string();
    assert!(
        msg.contains("velocity_momentum") && msg.contains("force_position"),
        "{msg}"
    );
    assert_eq!(out, Down::default());
    out.decode_on(&buf, PortKind::VelocityMomentum).unwrap();
    assert_eq!(out, d);
    let u = Up::<2>::default();
    let mut buf = [0u8; Up::<2>::LEN];
    u.encode(&mut buf).unwrap();
    let mut up = Up::<2> {
        seq: 77,
        ..Up::default()
    };
    let e = up.decode_on(&buf, PortKind::VelocityMomentum).unwrap_err();
    assert!(matches!(
        e,
        WireError::PortMismatch {
            what: "up",
            expected: PortKind::VelocityMomentum,
            got: PortKind::ForcePosition
        }
    ));
    assert_eq!(up.seq, 77);
    // the steering's range follows the port: 20 m/s is beyond 5 m/s, 20 N within 30 N
    let lim = Limits {
        max_force: 30.0,
        max_velocity: 5.0,
        ..Limits::default()
    };
    let fast = Up::<2> {
        steering: [20.0, 0.0],
        port: PortKind::VelocityMomentum,
        ..Up::default()
    };
    let e = lim.check_up(&fast).unwrap_err();
    assert!(e.to_string().contains("velocity"), "{e}");
    assert!(lim
        .check_up(&Up::<2> {
            port: PortKind::ForcePosition,
            ..fast
        })
        .is_ok());
}

/// The energy a loop's passivity limiter withheld unpaid (`unpaid_aj`, version 3): a negative
/// total is refused at decoding, one beyond `max_unpaid` by the range check, each naming the
/// field; the decoder's output is untouched. A total above 2^64 aJ goes through exactly.
#[test]
fn unpaid_totals_are_checked_and_exact() {
    let u = Up::<1> {
        unpaid_aj: (1i128 << 80) + 3,
        e_tank: 0.0,
        ..Up::default()
    };
    let mut buf = [0u8; Up::<1>::LEN];
    u.encode(&mut buf).unwrap();
    assert_eq!(Up::<1>::decode(&buf).unwrap().unpaid_aj, (1i128 << 80) + 3);
    // forged: −1 aJ behind a valid CRC (the field sits at bytes 152..168 for one DOF)
    let mut b = buf;
    b[152..168].copy_from_slice(&(-1i128).to_le_bytes());
    reseal(&mut b);
    let mut out = Up::<1> {
        seq: 5,
        ..Up::default()
    };
    let before = out;
    let e = out.decode_into(&b).unwrap_err();
    assert!(
        matches!(
            e,
            WireError::NegativeTotal {
                field: "unpaid_aj",
                value: -1
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("unpaid_aj"), "{e}");
    assert_eq!(out, before);
    // the encoder refuses it too
    let neg = Up::<1> {
        unpaid_aj: -5,
        ..Up::default()
    };
    assert_eq!(neg.encode(&mut buf).unwrap_err().kind(), "negative_total");
    // beyond the limit: 2 MJ against the default 1 MJ; 1 MJ itself passes
    let lim = Limits::default();
    let huge = Up::<1> {
        unpaid_aj: 2_000_000 * 1_000_000_000_000_000_000,
        ..Up::default()
    };
    let e = lim.check_up(&huge).unwrap_err();
    assert_eq!(e.kind(), "out_of_range");
    assert!(e.to_string().starts_with("unpaid_aj"), "{e}");
    let at = Up::<1> {
        unpaid_aj: 1_000_000 * 1_000_000_000_000_000_000,
        ..Up::default()
    };
    assert!(lim.check_up(&at).is_ok());
    // a limit that is not a number > 0 is refused by name
    let bad = Limits {
        max_unpaid: f64::NAN,
        ..Limits::default()
    };
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("max_unpaid"));
}
