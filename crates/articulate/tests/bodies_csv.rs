//! `articulate-cluster --csv`: the bodies as `feature,body,x,y` rows, agreeing with the bodies
//! file written beside it.

mod common;

use common::{run, stage_files, temp_dir};

#[test]
fn bodies_csv_matches_the_bodies_file() {
    let graph = stage_files().join("graph.bin");
    let dir = temp_dir("bodies-csv");
    let (bodies, csv) = (dir.join("b.bin"), dir.join("b.csv"));
    let o = run(
        "articulate-cluster",
        &[
            graph.to_str().unwrap(),
            "-o",
            bodies.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&bodies).unwrap();
    let set: articulate_cluster::BodySet =
        articulate_format::decode(&mut &bytes[..], "b.bin").unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("feature,body,x,y"));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), set.graph.features.len());
    let of = set.body_of_vertex();
    for (v, row) in rows.iter().enumerate() {
        let f = &set.graph.features[v];
        assert_eq!(row[0], f.id.to_string());
        let body: i64 = row[1].parse().unwrap();
        assert_eq!(body, of[v].map_or(-1, |b| b as i64));
        let x: f32 = row[2].parse().unwrap();
        let y: f32 = row[3].parse().unwrap();
        assert_eq!([x, y], f.positions[0]);
    }
    assert!(rows.iter().any(|r| r[1] == "-1") || set.noise.is_empty());
    assert!(set.bodies.len() >= 2);
}
