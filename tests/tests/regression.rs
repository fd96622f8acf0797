//! Every input a fuzzer ever crashed on (`tests/regression/<target>/*`), run through the same
//! harness as the fuzz target (`articulate_tests::fuzzing`), on stable and in CI; plus the seed
//! corpus built from the golden files, so the harnesses themselves stay correct.

use std::path::PathBuf;

use articulate_tests::fuzzing;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn fuzz_crashers_stay_fixed() {
    let mut ran = 0;
    for (target, harness) in fuzzing::TARGETS {
        let dir = root().join("regression").join(target);
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        files.sort();
        for f in files {
            let data = std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            // A panic names the file: the harness's own message does not.
            let r = std::panic::catch_unwind(|| harness(&data));
            assert!(r.is_ok(), "{target}: {} crashes again", f.display());
            ran += 1;
        }
    }
    eprintln!("{ran} regression inputs");
}

#[test]
fn harnesses_accept_the_seeds() {
    let golden = |n: &str| std::fs::read(root().join("../fixtures/golden").join(n)).unwrap();
    let tracks = golden("tracks.bin");
    fuzzing::container(&tracks);
    // The seed layout of the tracks harness reproduces the golden stream exactly.
    let seed = fuzzing::tracks_seed(&tracks);
    assert_eq!(fuzzing::tracks_stream(&seed), tracks);
    for s in seeds() {
        (s.harness)(&s.data);
    }
}

struct Seed {
    target: &'static str,
    name: &'static str,
    harness: fuzzing::Harness,
    data: Vec<u8>,
}

/// The stage files of the golden scene as this build writes them: the golden tracks through the
/// stage libraries. (Not the committed `fixtures/golden/*.bin` of the later stages: between a
/// format change and the rewrite of the golden files those do not decode, and seeds that do not
/// decode never reach the payload decoders.)
fn stage_files() -> Vec<(&'static str, Vec<u8>)> {
    fn encode<T: articulate_format::Payload>(v: &T) -> Vec<u8> {
        let mut b = Vec::new();
        articulate_format::encode(&mut b, v).unwrap();
        b
    }
    let tracks = articulate_tests::golden_tracks();
    let graph = articulate_graph::build_graph(&tracks, &Default::default()).unwrap();
    let g = encode(&graph);
    let bodies = articulate_cluster::cluster_graph(graph, &Default::default()).unwrap();
    let b = encode(&bodies);
    let joints = articulate_joints::find_joints(bodies, &Default::default()).unwrap();
    vec![
        ("tracks.bin", tracks.write(Vec::new()).unwrap()),
        ("graph.bin", g),
        ("bodies.bin", b),
        ("joints.bin", encode(&joints)),
    ]
}

/// The seed corpus of every fuzz target, from the golden scene (`fixtures/golden/`) and a few
/// hand-written texts and streams.
fn seeds() -> Vec<Seed> {
    let files = stage_files();
    let golden = |n: &str| {
        files
            .iter()
            .find(|(name, _)| *name == n)
            .map(|(_, b)| b.clone())
            .unwrap()
    };
    let payload = |n: &str| golden(n)[articulate_format::HEADER_LEN..].to_vec();
    let mut v = Vec::new();
    let mut add = |target, name, harness, data| {
        v.push(Seed {
            target,
            name,
            harness,
            data,
        })
    };
    for n in ["tracks.bin", "graph.bin", "bodies.bin", "joints.bin"] {
        add(
            "container",
            n,
            fuzzing::container as fuzzing::Harness,
            golden(n),
        );
    }
    add(
        "tracks",
        "golden",
        fuzzing::tracks,
        fuzzing::tracks_seed(&golden("tracks.bin")),
    );
    add("graph", "golden", fuzzing::graph, payload("graph.bin"));
    add("bodies", "golden", fuzzing::bodies, payload("bodies.bin"));
    add("joints", "golden", fuzzing::joints, payload("joints.bin"));
    add(
        "edgelist",
        "cliques",
        fuzzing::edgelist,
        b"# two 4-cliques joined by one edge\n1 2\n1 3\n1 4\n2 3\n2 4\n3 4\n5 6\n5 7\n5 8\n6 7\n6 8\n7 8\n4 5\n8 9\n"
            .to_vec(),
    );
    add(
        "edgelist",
        "weighted",
        fuzzing::edgelist,
        b"1 2 3\n2 3 3\n3 4 3\n7\t7\n".to_vec(),
    );
    let mut y4m = b"YUV4MPEG2 W8 H4 F25:1 Ip A1:1 C420jpeg XYSCSS=420JPEG\n".to_vec();
    for f in 0..2u8 {
        y4m.extend_from_slice(b"FRAME\n");
        y4m.extend((0..32u8).map(|i| i.wrapping_mul(7).wrapping_add(f)));
        y4m.extend([128u8; 16]);
    }
    add("y4m", "c420", fuzzing::y4m, y4m);
    add(
        "y4m",
        "mono",
        fuzzing::y4m,
        b"YUV4MPEG2 W4 H2 Cmono\nFRAME\n01234567FRAME\nabcdefgh".to_vec(),
    );
    v
}

/// `ARTICULATE_FUZZ_SEEDS=DIR cargo test -p articulate-tests --test regression seeds` writes the
/// seed corpus to `DIR/<target>/<name>` (see docs/reliability.md).
#[test]
fn seeds_can_be_written() {
    let Some(dir) = std::env::var_os("ARTICULATE_FUZZ_SEEDS") else {
        return;
    };
    for s in seeds() {
        let d = PathBuf::from(&dir).join(s.target);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(s.name), &s.data).unwrap();
    }
}
