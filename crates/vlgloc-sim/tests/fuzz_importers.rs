//! Every importer over mutated real files: the MCAP bags of `tests/fixtures/rosbag` (as
//! recorded, and with their chunks recompressed as zstd and lz4 after the mutation, so that
//! lying lengths reach the decompressor), the SQLite bag, the CDR messages they hold, a
//! bag directory's `metadata.yaml`, and CARMEN logs (a synthetic one, and the first scans of
//! the Radish Intel log when `../shared` holds it). Bytes are overwritten, bit-flipped,
//! replaced by extreme lengths at record boundaries, cut, removed and duplicated; CARMEN
//! tokens are replaced by extreme numbers.
//!
//! The property of every case: the importer returns, within 10 s, either a result or an
//! error that names the place (the file's path); it never panics, aborts, or asks for an
//! allocation beyond a few times the file's size and the cap it was given. The case counts
//! keep the suite to a few seconds; `VLGLOC_FUZZ_SCALE=50` multiplies them for a longer run.

#![cfg(feature = "bags")]

mod common;

use common::*;
use proptest::prelude::*;
use proptest::sample::Index;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;
use vlgloc_sim::dataset::carmen;
use vlgloc_sim::dataset::rosbag::messages::{self, Message};
use vlgloc_sim::dataset::rosbag::{Bag, RosbagParams, import};

#[global_allocator]
static ALLOC: Tracking = Tracking;

/// The cap the bags are opened with: small, so that a lying length shows.
const CAP: u64 = 8 << 20;
/// The longest a case may take.
const LIMIT: Duration = Duration::from_secs(10);

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture(rel: &str) -> &'static [u8] {
    static FILES: OnceLock<std::sync::Mutex<std::collections::HashMap<String, &'static [u8]>>> =
        OnceLock::new();
    let files = FILES.get_or_init(Default::default);
    let mut files = files.lock().unwrap();
    files.entry(rel.to_string()).or_insert_with(|| {
        let path = repo().join("tests/fixtures/rosbag").join(rel);
        std::fs::read(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .leak()
    })
}

// ---------------------------------------------------------------------------------------
// Mutations

/// Where a mutation lands: anywhere, or a few bytes into one of the file's records (its
/// opcode, its length, the first fields of its body: ids, string lengths, sizes).
#[derive(Clone, Debug)]
enum Target {
    Any(Index),
    Record(Index, u8),
}

#[derive(Clone, Debug)]
enum Mutation {
    Byte(Target, u8),
    Flip(Target, u8),
    Word64(Target, u64),
    Word32(Target, u32),
    Cut(Index),
    Remove(Index, usize),
    Duplicate(Index, Index, usize),
}

fn target() -> impl Strategy<Value = Target> {
    prop_oneof![
        any::<Index>().prop_map(Target::Any),
        (any::<Index>(), 0u8..48).prop_map(|(i, k)| Target::Record(i, k)),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let word64 = prop_oneof![
        Just(0u64),
        Just(u64::MAX),
        Just(1 << 40),
        Just(1 << 63),
        Just(u32::MAX as u64),
        Just(i64::MAX as u64 + 1),
        0u64..512,
        any::<u64>(),
    ];
    let word32 = prop_oneof![
        Just(0u32),
        Just(u32::MAX),
        Just(0xFFFF_FFF0),
        Just(1 << 31),
        0u32..512,
        any::<u32>(),
    ];
    // Mostly in place: a shift (cut, removal, duplication) loses the summary and the
    // records after it, so fewer cases would reach the decoders and the import.
    prop_oneof![
        3 => (target(), any::<u8>()).prop_map(|(t, v)| Mutation::Byte(t, v)),
        3 => (target(), 0u8..8).prop_map(|(t, b)| Mutation::Flip(t, b)),
        3 => (target(), word64).prop_map(|(t, v)| Mutation::Word64(t, v)),
        3 => (target(), word32).prop_map(|(t, v)| Mutation::Word32(t, v)),
        1 => any::<Index>().prop_map(Mutation::Cut),
        1 => (any::<Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Remove(i, n)),
        1 => (any::<Index>(), any::<Index>(), 1usize..256)
            .prop_map(|(a, b, n)| Mutation::Duplicate(a, b, n)),
    ]
}

fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    proptest::collection::vec(mutation(), 1..4)
}

/// The offsets of the records of an MCAP file: the data and summary sections, and the
/// records inside uncompressed chunks.
fn record_starts(bytes: &[u8]) -> Vec<usize> {
    fn walk(bytes: &[u8], mut pos: usize, end: usize, out: &mut Vec<usize>) {
        while pos + 9 <= end {
            out.push(pos);
            let op = bytes[pos];
            let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
            let body = pos + 9;
            if len > end - body {
                return;
            }
            if op == 0x06 && len >= 40 {
                let clen =
                    u32::from_le_bytes(bytes[body + 28..body + 32].try_into().unwrap()) as usize;
                let records = body + 40 + clen;
                if clen == 0 && records <= body + len {
                    walk(bytes, records, body + len, out);
                }
            }
            pos = body + len;
        }
    }
    let mut out = vec![];
    if bytes.len() > 8 {
        walk(bytes, 8, bytes.len(), &mut out);
    }
    out
}

fn position(t: &Target, len: usize, records: &[usize]) -> usize {
    match t {
        Target::Any(i) => i.index(len.max(1)),
        Target::Record(i, k) if !records.is_empty() => {
            records[i.index(records.len())] + *k as usize
        }
        Target::Record(_, k) => *k as usize,
    }
}

fn overwrite(bytes: &mut [u8], at: usize, with: &[u8]) {
    for (k, b) in with.iter().enumerate() {
        if let Some(x) = bytes.get_mut(at + k) {
            *x = *b;
        }
    }
}

fn apply(original: &[u8], muts: &[Mutation]) -> Vec<u8> {
    let records = record_starts(original);
    let mut b = original.to_vec();
    for m in muts {
        let len = b.len();
        if len == 0 {
            break;
        }
        match m {
            Mutation::Byte(t, v) => overwrite(&mut b, position(t, len, &records), &[*v]),
            Mutation::Flip(t, bit) => {
                let at = position(t, len, &records);
                if let Some(x) = b.get_mut(at) {
                    *x ^= 1 << bit;
                }
            }
            Mutation::Word64(t, v) => {
                overwrite(&mut b, position(t, len, &records), &v.to_le_bytes())
            }
            Mutation::Word32(t, v) => {
                overwrite(&mut b, position(t, len, &records), &v.to_le_bytes())
            }
            Mutation::Cut(i) => b.truncate(i.index(len)),
            Mutation::Remove(i, n) => {
                let at = i.index(len);
                b.drain(at..(at + n).min(len));
            }
            Mutation::Duplicate(from, to, n) => {
                let at = from.index(len);
                let piece = b[at..(at + n).min(len)].to_vec();
                let to = to.index(len);
                b.splice(to..to, piece);
            }
        }
    }
    b
}

/// The file with each uncompressed chunk's records compressed with `codec` (the chunk
/// header's sizes and CRC kept, or the CRC zeroed when `zero_crc`), as far as the
/// top-level records can still be framed.
fn recompress(bytes: &[u8], codec: &str, zero_crc: bool) -> Vec<u8> {
    if bytes.len() < 8 {
        return bytes.to_vec();
    }
    let mut out = bytes[..8].to_vec();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap());
        let body = pos + 9;
        if len > (bytes.len() - body) as u64 {
            break;
        }
        let b = &bytes[body..body + len as usize];
        let rebuilt = (op == 0x06 && b.len() >= 40)
            .then(|| {
                let clen = u32::from_le_bytes(b[28..32].try_into().unwrap()) as usize;
                let size_at = 32usize.checked_add(clen)?;
                let csize = u64::from_le_bytes(b.get(size_at..size_at + 8)?.try_into().unwrap());
                let data = b.get(size_at + 8..(size_at + 8).checked_add(csize as usize)?)?;
                let compressed = compress(codec, data);
                let mut chunk = b[..24].to_vec();
                chunk.extend_from_slice(if zero_crc { &[0; 4] } else { &b[24..28] });
                string(&mut chunk, codec);
                chunk.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
                chunk.extend_from_slice(&compressed);
                Some(record(0x06, &chunk))
            })
            .flatten();
        match rebuilt {
            Some(r) => out.extend(r),
            None => out.extend_from_slice(&bytes[pos..body + len as usize]),
        }
        pos = body + len as usize;
    }
    out.extend_from_slice(&bytes[pos..]);
    out
}

// ---------------------------------------------------------------------------------------
// The properties

/// An error must name the place: the case's directory (the bag's or the output's path).
fn assert_names_the_place(outcome: Result<(), String>, dir: &str) {
    if let Err(e) = outcome {
        assert!(e.contains(dir), "an error that names no place: {e}");
    }
}

/// Nothing allocated beyond the cap's double and a few times the file (the reader's
/// buffers, the file's records, a chunk decompressed).
fn assert_bounded(largest: usize, file_len: usize) {
    let bound = 2 * CAP as usize + 4 * file_len + (4 << 20);
    assert!(
        largest <= bound,
        "an allocation of {largest} bytes for a file of {file_len} (bound {bound})"
    );
}

/// Open the bag at `name` in a fresh directory (written by `write`), read every message,
/// decode it, and import it with `params`.
fn check_bag(name: &'static str, bytes: Vec<u8>, params: RosbagParams) {
    let len = bytes.len();
    let ((outcome, dir), largest) = bounded(LIMIT, move || {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().display().to_string();
        let path = tmp.path().join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&path, &bytes).unwrap();
        let open_at = if name.ends_with("metadata.yaml") {
            path.parent().unwrap().to_path_buf()
        } else {
            path.clone()
        };
        if name.ends_with("metadata.yaml") {
            let mcap = "robot-mcap.mcap";
            std::fs::write(
                path.with_file_name(mcap),
                fixture(&format!("robot-mcap/{mcap}")),
            )
            .unwrap();
        }
        let outcome = Bag::open_within(&open_at, CAP)
            .and_then(|bag| {
                bag.read(&|_| true, &mut |m| {
                    if let Some(Err(e)) = messages::decode(m.type_name, m.data) {
                        assert!(e.offset <= m.data.len(), "{e} in {} bytes", m.data.len());
                    }
                    Ok(())
                })?;
                import(&bag, &tmp.path().join("ds"), &params, &|_, _| {})
            })
            .map(|_| ())
            .map_err(|e| e.to_string());
        (outcome, dir)
    });
    assert_names_the_place(outcome, &dir);
    assert_bounded(largest, len);
}

fn robot_params(gt: &str, cams: &[&str]) -> RosbagParams {
    RosbagParams {
        scan_topic: Some("/scan".into()),
        image_topics: cams.iter().map(|c| c.to_string()).collect(),
        odom_topic: Some("/odom".into()),
        ground_truth_topic: Some(gt.into()),
        period_s: 0.4,
        ..Default::default()
    }
}

fn robot_mcap_params() -> RosbagParams {
    robot_params(
        "/ground_truth",
        &[
            "/cam/front/image_raw",
            "/cam/left/compressed",
            "/cam/right/compressed",
        ],
    )
}

/// `cases` per property, times `VLGLOC_FUZZ_SCALE` when set (e.g. 50 for a longer run).
fn config(cases: u32) -> ProptestConfig {
    let scale: u32 = std::env::var("VLGLOC_FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    ProptestConfig {
        cases: cases.saturating_mul(scale.max(1)),
        max_shrink_iters: 200,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config(96))]

    #[test]
    fn mcap_bag_mutated(muts in mutations()) {
        let bytes = apply(fixture("robot-mcap/robot-mcap.mcap"), &muts);
        check_bag("robot.mcap", bytes, robot_mcap_params());
    }

    #[test]
    fn mcap_bag_mutated_then_recompressed(
        muts in mutations(),
        lz4 in any::<bool>(),
        zero_crc in any::<bool>(),
    ) {
        let bytes = apply(fixture("robot-mcap/robot-mcap.mcap"), &muts);
        let bytes = recompress(&bytes, if lz4 { "lz4" } else { "zstd" }, zero_crc);
        check_bag("robot.mcap", bytes, robot_mcap_params());
    }

    #[test]
    fn sqlite_bag_mutated(muts in mutations()) {
        let bytes = apply(fixture("robot-sqlite/robot-sqlite.db3"), &muts);
        let params = robot_params(
            "/amcl_pose",
            &["/cam/front/image_raw", "/cam/left/image_raw", "/cam/right/compressed"],
        );
        check_bag("robot.db3", bytes, params);
    }
}

proptest! {
    #![proptest_config(config(32))]

    #[test]
    fn zstd_bag_with_a_summary_mutated(muts in mutations()) {
        let bytes = apply(fixture("corrupt-mcap/corrupt-mcap.mcap"), &muts);
        let params = RosbagParams {
            scan_topic: Some("/scan".into()),
            odom_topic: Some("/odom".into()),
            period_s: 0.0,
            ..Default::default()
        };
        check_bag("corrupt.mcap", bytes, params);
    }

    #[test]
    fn demo_store_bag_mutated(muts in mutations()) {
        let bytes = apply(fixture("demo-store/demo-store.mcap"), &muts);
        let params = robot_params(
            "/ground_truth",
            &[
                "/camera/front/image/compressed",
                "/camera/left/image/compressed",
                "/camera/right/image/compressed",
            ],
        );
        check_bag("demo-store.mcap", bytes, params);
    }

    #[test]
    fn bag_directory_metadata_mutated(muts in mutations()) {
        let bytes = apply(fixture("robot-mcap/metadata.yaml"), &muts);
        check_bag("bag/metadata.yaml", bytes, robot_mcap_params());
    }
}

// ---------------------------------------------------------------------------------------
// CDR

/// Every message of the robot bags: (type, CDR bytes).
fn cdr_messages() -> &'static [(String, Vec<u8>)] {
    static ALL: OnceLock<Vec<(String, Vec<u8>)>> = OnceLock::new();
    ALL.get_or_init(|| {
        let mut all = vec![];
        for bag in ["robot-mcap", "robot-sqlite", "demo-store"] {
            let bag = Bag::open(&repo().join("tests/fixtures/rosbag").join(bag)).unwrap();
            bag.read(&|_| true, &mut |m| {
                all.push((m.type_name.to_string(), m.data.to_vec()));
                Ok(())
            })
            .unwrap();
        }
        assert!(all.len() > 100);
        all
    })
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn cdr_messages_mutated(
        pick in any::<Index>(),
        as_type in any::<Index>(),
        other_type in any::<bool>(),
        muts in mutations(),
    ) {
        let all = cdr_messages();
        let (type_name, data) = &all[pick.index(all.len())];
        let type_name = if other_type {
            Message::TYPES[as_type.index(Message::TYPES.len())].to_string()
        } else {
            type_name.clone()
        };
        let data = apply(data, &muts);
        let len = data.len();
        let (_, largest) = bounded(LIMIT, move || {
            if let Some(Err(e)) = messages::decode(&type_name, &data) {
                assert!(e.offset <= data.len(), "{e} in {} bytes", data.len());
                assert!(!e.detail.is_empty());
            }
        });
        prop_assert!(largest <= 4 * len + 4096, "{largest} bytes for a message of {len}");
    }
}

// ---------------------------------------------------------------------------------------
// CARMEN

/// A short corrected log: three scans of five beams along a corridor.
const SYNTHETIC_LOG: &str = "# CARMEN Logfile
PARAM robot_frontlaser_offset 0.0 nohost 0
ODOM 0 0 0 0 0 0 0.000246 pippo 0.000246
FLASER 5 1.0 2.0 81.91 0.5 1.5 0.0 0.0 0.1 0.0 0.0 0.1 10.5 pippo 10.6
FLASER 5 1.1 2.1 3.0 0.6 1.4 0.5 0.0 0.12 0.5 0.0 0.12 11.0 pippo 11.1
NEFF 1.0
FLASER 5 1.2 2.2 3.1 0.7 1.3 1.0 0.1 0.15 1.0 0.1 0.15 11.5 pippo 11.6
";

/// The first 30 FLASER lines of the Radish Intel log, when `../shared` holds it.
fn intel_slice() -> Option<&'static str> {
    static SLICE: OnceLock<Option<String>> = OnceLock::new();
    SLICE
        .get_or_init(|| {
            let path = repo().join("../shared/data/radish/intel.log.gz");
            if !path.exists() {
                eprintln!("skipping the Intel log: {} not found", path.display());
                return None;
            }
            let mut text = String::new();
            std::io::Read::read_to_string(
                &mut flate2::read::MultiGzDecoder::new(std::fs::File::open(&path).unwrap()),
                &mut text,
            )
            .unwrap();
            let slice: Vec<&str> = text
                .lines()
                .filter(|l| l.starts_with("FLASER"))
                .take(30)
                .collect();
            Some(slice.join("\n") + "\n")
        })
        .as_deref()
}

/// Tokens that replace a log's numbers.
const EXTREMES: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "0",
    "-1",
    "-0",
    "100000",
    "100001",
    "99999999999999999999",
    "1e7",
    "5e-324",
    "FLASER",
    "#",
    "",
];

#[derive(Clone, Debug)]
enum LogMutation {
    Token(Index, Index),
    Line(Index),
    Bytes(Vec<Mutation>),
}

fn log_mutation() -> impl Strategy<Value = LogMutation> {
    prop_oneof![
        3 => (any::<Index>(), any::<Index>()).prop_map(|(t, v)| LogMutation::Token(t, v)),
        1 => any::<Index>().prop_map(LogMutation::Line),
        1 => mutations().prop_map(LogMutation::Bytes),
    ]
}

fn mutate_log(text: &str, muts: &[LogMutation]) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    for m in muts {
        match m {
            LogMutation::Token(t, v) => {
                let s = String::from_utf8_lossy(&bytes).into_owned();
                let mut tokens: Vec<String> = s.split(' ').map(String::from).collect();
                let k = t.index(tokens.len());
                tokens[k] = EXTREMES[v.index(EXTREMES.len())].to_string();
                bytes = tokens.join(" ").into_bytes();
            }
            LogMutation::Line(i) => {
                // A line repeated: a duplicated scan, or one of another beam count.
                let s = String::from_utf8_lossy(&bytes).into_owned();
                let lines: Vec<&str> = s.lines().collect();
                if !lines.is_empty() {
                    let line = lines[i.index(lines.len())];
                    bytes.extend_from_slice(format!("{line}\n").as_bytes());
                }
            }
            LogMutation::Bytes(ms) => bytes = apply(&bytes, ms),
        }
    }
    bytes
}

fn check_log(bytes: Vec<u8>, gzip: bool) {
    let len = bytes.len();
    let ((outcome, dir), largest) = bounded(LIMIT, move || {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().display().to_string();
        let path = tmp
            .path()
            .join(if gzip { "fuzz.log.gz" } else { "fuzz.log" });
        let bytes = if gzip {
            let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
            e.write_all(&bytes).unwrap();
            e.finish().unwrap()
        } else {
            bytes
        };
        std::fs::write(&path, &bytes).unwrap();
        let outcome = carmen::import(&path, &tmp.path().join("ds"), &Default::default())
            .map(|_| ())
            .map_err(|e| e.to_string());
        (outcome, dir)
    });
    assert_names_the_place(outcome, &dir);
    // The map: at most the grid cap's cells of 4-byte log-odds.
    let grid = vlgloc_core::limits::Limits::default().max_grid_cells;
    assert!(
        largest <= 4 * grid + 64 * len + (4 << 20),
        "an allocation of {largest} bytes for a log of {len}"
    );
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn carmen_log_mutated(
        muts in proptest::collection::vec(log_mutation(), 1..5),
        intel in any::<bool>(),
        gzip in any::<bool>(),
    ) {
        let text = if intel { intel_slice().unwrap_or(SYNTHETIC_LOG) } else { SYNTHETIC_LOG };
        check_log(mutate_log(text, &muts), gzip);
    }
}
