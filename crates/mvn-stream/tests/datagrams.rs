//! Datagram parsing against byte layouts written out by hand from the specification, encoder
//! round trips (proptest), reassembly of split samples in any order, several characters,
//! unknown types and damaged datagrams.

#![allow(clippy::unwrap_used, reason = "tests")]

use mvn_stream::datagram::{
    JointAngle, MetaData, ScaleInfo, ScalePoint, ScaleSegment, SegmentPose, TimeCode, message_type,
};
use mvn_stream::{DatagramHeader, Payload, Reassembler, StreamError, datagram};
use proptest::prelude::*;

/// A header written byte by byte from spec 2.4.1 (not through the encoder).
#[allow(clippy::too_many_arguments, reason = "one argument per header field")]
fn raw_header(
    kind: &[u8; 2],
    sample: u32,
    counter: u8,
    items: u8,
    time_ms: u32,
    character: u8,
    payload_len: u16,
) -> Vec<u8> {
    let mut v = b"MXTP".to_vec();
    v.extend_from_slice(kind);
    v.extend_from_slice(&sample.to_be_bytes());
    v.push(counter);
    v.push(items);
    v.extend_from_slice(&time_ms.to_be_bytes());
    v.push(character);
    v.extend_from_slice(&[23, 0, 0, 0, 0]);
    v.extend_from_slice(&payload_len.to_be_bytes());
    assert_eq!(v.len(), 24);
    v
}

fn raw_pose(segment_ids: &[u32]) -> Vec<u8> {
    let mut p = Vec::new();
    for &id in segment_ids {
        p.extend_from_slice(&id.to_be_bytes());
        for x in [1.5f32, -2.0, 100.25, 1.0, 0.0, 0.0, 0.0] {
            p.extend_from_slice(&x.to_bits().to_be_bytes());
        }
    }
    p
}

#[test]
fn header_fields_sit_where_the_specification_puts_them() {
    // Sample 0x01020304, datagram counter 0x80 (one datagram), 1 item, time 0x0A0B0C0D ms,
    // character 3; one pose item of 32 bytes.
    let payload = raw_pose(&[1]);
    let mut d = raw_header(b"02", 0x0102_0304, 0x80, 1, 0x0A0B_0C0D, 3, 32);
    d.extend_from_slice(&payload);
    let (h, p) = DatagramHeader::parse(&d).unwrap();
    assert_eq!(h.message_type, 2);
    assert_eq!(h.sample_counter, 16_909_060);
    assert_eq!((h.datagram_index, h.last), (0, true));
    assert_eq!(h.item_count, 1);
    assert_eq!(h.time_code_ms, 168_496_141);
    assert_eq!(h.character_id, 3);
    assert_eq!(h.body_segment_count, 23);
    assert_eq!(h.payload_len, 32);
    assert_eq!(p.len(), 32);
    // Re-encoding gives the same bytes.
    let mut again = Vec::new();
    h.encode(&mut again);
    assert_eq!(again, d[..24]);
    // Spec 2.4.1.3: counters 0, 1, 0x82 for a sample in three datagrams.
    let mut d2 = d.clone();
    d2[10] = 0x82;
    let (h2, _) = DatagramHeader::parse(&d2).unwrap();
    assert_eq!((h2.datagram_index, h2.last), (2, true));
}

#[test]
fn pose_values_decode_as_big_endian_floats() {
    let payload = raw_pose(&[5]);
    let Payload::Pose(p) = Payload::decode(2, 1, &payload).unwrap().unwrap() else {
        panic!("not a pose");
    };
    assert_eq!(p[0].segment_id, 5);
    assert_eq!(p[0].position_cm, [1.5, -2.0, 100.25]);
    assert_eq!(p[0].orientation, [1.0, 0.0, 0.0, 0.0]);
}

#[test]
fn joint_angles_time_code_and_meta_decode_from_spec_bytes() {
    // Spec 2.5.10's example: the Sacrum point, local ID 13, on the Pelvis (ID 1): 269.
    let mut j = Vec::new();
    j.extend_from_slice(&269u32.to_be_bytes());
    j.extend_from_slice(&(256u32 * 2 + 1).to_be_bytes());
    for a in [10.0f32, -20.0, 30.5] {
        j.extend_from_slice(&a.to_be_bytes());
    }
    let Payload::JointAngles(v) = Payload::decode(20, 1, &j).unwrap().unwrap() else {
        panic!()
    };
    assert_eq!(v[0].parent_segment_id(), 1);
    assert_eq!(v[0].child_segment_id(), 2);
    assert_eq!(v[0].angles_deg, [10.0, -20.0, 30.5]);

    let Payload::TimeCode(t) = Payload::decode(25, 1, b"01:02:03.456").unwrap().unwrap() else {
        panic!()
    };
    assert_eq!(t.to_ms(), 3_723_456);
    assert!(Payload::decode(25, 1, b"01:62:03.456").unwrap().is_err());
    assert!(Payload::decode(25, 1, b"01:02:03,456").unwrap().is_err());

    let Payload::MetaData(m) = Payload::decode(12, 1, b"color:ff0000\nname:Worker\nfoo:bar\n")
        .unwrap()
        .unwrap()
    else {
        panic!()
    };
    assert_eq!(m.name.as_deref(), Some("Worker"));
    assert_eq!(m.color.as_deref(), Some("ff0000"));
    assert_eq!(m.unknown_tags, 1);
}

#[test]
fn scale_info_decodes_strings_as_length_prefixed_utf8() {
    let mut s = Vec::new();
    s.extend_from_slice(&1u32.to_be_bytes());
    s.extend_from_slice(&6i32.to_be_bytes());
    s.extend_from_slice(b"Pelvis");
    for x in [0.0f32, 0.0, 95.0] {
        s.extend_from_slice(&x.to_be_bytes());
    }
    s.extend_from_slice(&1u32.to_be_bytes());
    s.extend_from_slice(&1u16.to_be_bytes());
    s.extend_from_slice(&13u16.to_be_bytes());
    s.extend_from_slice(&7i32.to_be_bytes());
    s.extend_from_slice(b"pSacrum");
    s.extend_from_slice(&4u32.to_be_bytes());
    for x in [-10.0f32, 0.0, 2.5] {
        s.extend_from_slice(&x.to_be_bytes());
    }
    let Payload::ScaleInfo(info) = Payload::decode(13, 2, &s).unwrap().unwrap() else {
        panic!()
    };
    assert_eq!(info.segments[0].name, "Pelvis");
    assert_eq!(info.segments[0].origin, [0.0, 0.0, 95.0]);
    assert_eq!(info.points[0].name, "pSacrum");
    assert_eq!(
        (info.points[0].segment_id, info.points[0].point_id),
        (1, 13)
    );
    assert_eq!(info.points[0].flags, 4);
    // A count beyond the bytes left is refused before anything is read or allocated.
    let mut bad = s.clone();
    bad[..4].copy_from_slice(&u32::MAX.to_be_bytes());
    assert!(matches!(
        Payload::decode(13, 2, &bad).unwrap(),
        Err(StreamError::InvalidField { .. })
    ));
    // Trailing bytes are corruption.
    let mut long = s;
    long.push(0);
    assert!(Payload::decode(13, 2, &long).unwrap().is_err());
}

#[test]
fn every_header_rule_names_its_field() {
    let good = {
        let mut d = raw_header(b"02", 1, 0x80, 1, 0, 0, 32);
        d.extend_from_slice(&raw_pose(&[1]));
        d
    };
    let field_of = |d: &[u8]| match DatagramHeader::parse(d)
        .and_then(|(h, p)| {
            Payload::decode(h.message_type, usize::from(h.item_count), p)
                .unwrap()
                .map(|_| ())
        })
        .unwrap_err()
    {
        StreamError::InvalidField { field, .. } => field,
        StreamError::Truncated { field, .. } => field.to_owned(),
        e => panic!("{e}"),
    };
    let mut d = good.clone();
    d[0] = b'N';
    assert_eq!(field_of(&d), "ID string");
    let mut d = good.clone();
    d[5] = b'x';
    assert_eq!(field_of(&d), "ID string (message type)");
    let mut d = good.clone();
    d[17] = 24;
    assert_eq!(field_of(&d), "number of body segments");
    let mut d = good.clone();
    d[18] = 5;
    assert_eq!(field_of(&d), "number of props");
    let mut d = good.clone();
    d[19] = 20;
    assert_eq!(field_of(&d), "number of finger tracking data segments");
    let mut d = good.clone();
    d.pop();
    assert_eq!(field_of(&d), "payload");
    let mut d = good.clone();
    d.push(0);
    assert_eq!(field_of(&d), "size of payload");
    assert_eq!(field_of(&good[..10]), "datagram counter");
    // A NaN position.
    let mut d = good.clone();
    d[28..32].copy_from_slice(&f32::NAN.to_be_bytes());
    assert_eq!(field_of(&d), "segment position x (item 0)");
    // A quaternion of norm 2.
    let mut d = good.clone();
    d[40..44].copy_from_slice(&2.0f32.to_be_bytes());
    assert!(field_of(&d).starts_with("segment rotation"));
    // Segment ID 0.
    let mut d = good;
    d[24..28].copy_from_slice(&0u32.to_be_bytes());
    assert_eq!(field_of(&d), "segment ID (item 0)");
}

fn pose_items(n: usize) -> Vec<SegmentPose> {
    (0..n)
        .map(|i| SegmentPose {
            segment_id: u32::try_from(i + 1).unwrap(),
            position_cm: [i as f32, 2.0 * i as f32, -(i as f32)],
            orientation: [0.0, 1.0, 0.0, 0.0],
        })
        .collect()
}

fn header(kind: u8, sample: u32, character: u8) -> DatagramHeader {
    DatagramHeader {
        message_type: kind,
        sample_counter: sample,
        datagram_index: 0,
        last: true,
        item_count: 0,
        time_code_ms: 1000 + sample,
        character_id: character,
        body_segment_count: 23,
        prop_count: 0,
        finger_segment_count: 0,
        reserved: 0,
        payload_len: 0,
    }
}

/// A pose of 23 segments split into datagrams of `per` items.
fn split_pose(sample: u32, character: u8, per: usize) -> Vec<Vec<u8>> {
    let items = pose_items(23);
    let chunks: Vec<_> = items.chunks(per).collect();
    let n = chunks.len();
    chunks
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            let mut h = header(2, sample, character);
            h.datagram_index = u8::try_from(i).unwrap();
            h.last = i + 1 == n;
            h.item_count = u8::try_from(c.len()).unwrap();
            datagram(h, &Payload::Pose(c.to_vec()))
        })
        .collect()
}

#[test]
fn split_samples_reassemble_in_any_order_and_characters_stay_apart() {
    let mut r = Reassembler::new();
    // Character 0 in four datagrams, character 1 in three, interleaved and out of order.
    let a = split_pose(10, 0, 6);
    let b = split_pose(10, 1, 8);
    assert_eq!((a.len(), b.len()), (4, 3));
    let order = [&a[3], &b[1], &a[0], &b[2], &a[2], &b[0], &a[1]];
    let mut done = Vec::new();
    for d in order {
        if let Some(m) = r.push(d).unwrap() {
            done.push(m);
        }
    }
    assert_eq!(done.len(), 2);
    for m in &done {
        assert_eq!(m.item_count, 23);
        assert_eq!(m.payload, Payload::Pose(pose_items(23)));
    }
    assert_eq!(done[0].header.character_id, 1);
    assert_eq!(done[0].datagrams, 3);
    assert_eq!(done[1].header.character_id, 0);
    assert_eq!(done[1].datagrams, 4);
    // A repeated part is counted, not used twice.
    let c = split_pose(11, 0, 12);
    assert!(r.push(&c[0]).unwrap().is_none());
    assert!(r.push(&c[0]).unwrap().is_none());
    assert_eq!(r.stats().duplicate, 1);
    // A newer sample before the rest of sample 11 abandons it.
    let d = split_pose(12, 0, 12);
    assert!(r.push(&d[0]).unwrap().is_none());
    assert_eq!(r.stats().incomplete, 1);
    // The rest of sample 11 is now stale.
    assert!(r.push(&c[1]).unwrap().is_none());
    assert_eq!(r.stats().stale, 1);
    assert!(r.push(&d[1]).unwrap().is_some());
}

#[test]
fn unknown_types_are_skipped_by_their_size_and_counted() {
    let mut r = Reassembler::new();
    for kind in [b"01", b"05", b"21", b"99"] {
        let mut d = raw_header(kind, 1, 0x80, 2, 0, 0, 7);
        d.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7]);
        assert!(r.push(&d).unwrap().is_none());
    }
    let s = r.stats();
    assert_eq!(s.unknown_type, 4);
    assert_eq!(
        (
            s.unknown_by_type[1],
            s.unknown_by_type[5],
            s.unknown_by_type[21],
            s.unknown_by_type[99]
        ),
        (1, 1, 1, 1)
    );
    assert_eq!(s.dropped(), 0);
}

#[test]
fn a_pose_whose_items_disagree_with_the_header_counts_is_corrupt() {
    let mut r = Reassembler::new();
    let mut h = header(2, 1, 0);
    h.item_count = 3;
    let d = datagram(h, &Payload::Pose(pose_items(3)));
    assert!(r.push(&d).is_err());
    assert_eq!(r.stats().corrupt, 1);
    // A truncated one is counted as such, and a good one still goes through afterwards.
    let good = split_pose(2, 0, 23).remove(0);
    assert!(r.push(&good[..good.len() - 5]).is_err());
    assert_eq!(r.stats().truncated, 1);
    assert!(r.push(&good).unwrap().is_some());
}

fn arb_f(bound: f32) -> impl Strategy<Value = f32> {
    -bound..bound
}

fn arb_payload() -> impl Strategy<Value = Payload> {
    let quat = (arb_f(1.0), arb_f(1.0), arb_f(1.0), arb_f(1.0))
        .prop_filter("non-zero", |q| {
            q.0.abs() + q.1.abs() + q.2.abs() + q.3.abs() > 0.1
        })
        .prop_map(|(a, b, c, d)| {
            let n = (a * a + b * b + c * c + d * d).sqrt();
            [a / n, b / n, c / n, d / n]
        });
    let seg = (1u32..=255, [arb_f(1e4), arb_f(1e4), arb_f(1e4)], quat).prop_map(
        |(segment_id, position_cm, orientation)| SegmentPose {
            segment_id,
            position_cm,
            orientation,
        },
    );
    let joint = (
        256u32..65_536,
        256u32..65_536,
        [arb_f(360.0), arb_f(360.0), arb_f(360.0)],
    )
        .prop_map(|(p, c, angles_deg)| JointAngle {
            parent_point_id: p,
            child_point_id: c,
            angles_deg,
        });
    let name = "[a-zA-Z0-9 _é]{0,20}";
    prop_oneof![
        prop::collection::vec(seg, 0..60).prop_map(Payload::Pose),
        prop::collection::vec(joint, 0..60).prop_map(Payload::JointAngles),
        [arb_f(1e4), arb_f(1e4), arb_f(1e4)].prop_map(Payload::CenterOfMass),
        (0u64..360_000_000).prop_map(|ms| Payload::TimeCode(TimeCode::from_ms(ms))),
        (
            prop::option::of(name),
            prop::option::of("[0-9]{1,8}"),
            prop::option::of("[0-9a-f]{6}")
        )
            .prop_map(|(name, xmid, color)| Payload::MetaData(MetaData {
                name,
                xmid,
                color,
                unknown_tags: 0
            })),
        (
            prop::collection::vec((name, [arb_f(1e4), arb_f(1e4), arb_f(1e4)]), 0..5),
            prop::collection::vec(
                (
                    any::<u16>(),
                    any::<u16>(),
                    name,
                    any::<u32>(),
                    [arb_f(1e4), arb_f(1e4), arb_f(1e4)]
                ),
                0..5
            )
        )
            .prop_map(|(s, p)| Payload::ScaleInfo(ScaleInfo {
                segments: s
                    .into_iter()
                    .map(|(name, origin)| ScaleSegment { name, origin })
                    .collect(),
                points: p
                    .into_iter()
                    .map(|(segment_id, point_id, name, flags, position)| ScalePoint {
                        segment_id,
                        point_id,
                        name,
                        flags,
                        position
                    })
                    .collect(),
            })),
    ]
}

proptest! {
    #[test]
    fn payloads_round_trip(payload in arb_payload(), sample in any::<u32>(), character in any::<u8>()) {
        let mut h = header(payload.message_type(), sample, character);
        h.body_segment_count = 0; // any pose item count
        h.item_count = u8::try_from(payload.item_count()).unwrap();
        let d = datagram(h, &payload);
        let mut r = Reassembler::new();
        let m = r.push(&d).unwrap().unwrap();
        prop_assert_eq!(m.payload, payload);
        prop_assert_eq!(m.header.sample_counter, sample);
        prop_assert_eq!(m.header.character_id, character);
    }

    #[test]
    fn split_poses_round_trip_in_any_order(per in 1usize..23, seed in any::<u64>()) {
        let mut parts = split_pose(5, 0, per);
        // A Fisher–Yates shuffle from the seed.
        let mut s = seed;
        for i in (1..parts.len()).rev() {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            let j = usize::try_from(s >> 33).unwrap() % (i + 1);
            parts.swap(i, j);
        }
        let mut r = Reassembler::new();
        let got: Vec<_> = parts.iter().filter_map(|d| r.push(d).unwrap()).collect();
        prop_assert_eq!(got.len(), 1);
        prop_assert_eq!(&got[0].payload, &Payload::Pose(pose_items(23)));
    }

    #[test]
    fn damaged_datagrams_never_panic_and_are_counted(
        payload in arb_payload(),
        cut in any::<usize>(),
        flips in prop::collection::vec((any::<usize>(), any::<u8>()), 0..4),
    ) {
        let mut h = header(payload.message_type(), 1, 0);
        h.body_segment_count = 0;
        h.item_count = u8::try_from(payload.item_count()).unwrap();
        let mut d = datagram(h, &payload);
        let len = d.len();
        for (at, x) in flips {
            d[at % len] ^= x;
        }
        d.truncate(cut % (len + 1));
        let mut r = Reassembler::new();
        let result = r.push(&d);
        let s = r.stats().clone();
        match result {
            Ok(Some(_)) => prop_assert_eq!(s.messages, 1),
            Ok(None) => prop_assert_eq!(s.truncated + s.corrupt + s.messages, 0),
            Err(_) => prop_assert_eq!(s.truncated + s.corrupt, 1),
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let mut r = Reassembler::new();
        let _ = r.push(&bytes);
        let mut with_prefix = b"MXTP".to_vec();
        with_prefix.extend_from_slice(&bytes);
        let _ = r.push(&with_prefix);
        prop_assert_eq!(r.stats().datagrams, 2);
    }
}

#[test]
fn the_message_types_decoded_are_the_issue_s() {
    assert_eq!(message_type::DECODED, [2, 12, 13, 20, 24, 25]);
}
