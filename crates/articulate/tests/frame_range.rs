//! `articulate-track --frames A..B`: only that range of the source is tracked, from both passes of
//! the focus pass, and a range that selects nothing or is malformed is refused. Also
//! `articulate-track --no-monitor`.

mod common;

use common::{run, scissors_frames, temp_dir};

#[test]
fn a_frame_range_tracks_only_those_frames() {
    let frames = scissors_frames();
    let dir = temp_dir("frame-range");
    let out = dir.join("range.tracks");
    let o = run(
        "articulate-track",
        &[
            frames.to_str().unwrap(),
            "--frames",
            "10..40",
            "-o",
            out.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&out).unwrap();
    let read = articulate_traj::read_tracks(&mut &bytes[..], "range.tracks").unwrap();
    assert!(!read.truncated);
    assert_eq!(read.tracks.frames, 30);
    assert!(read.tracks.header.source.ends_with("[frames 10..40]"));
    // The tracks start at frame 10 of the source: the range's first frame is the whole
    // source's tenth, so the features detected there are those a tracker sees at frame 10.
    let whole = dir.join("whole.tracks");
    let o = run(
        "articulate-track",
        &[
            frames.to_str().unwrap(),
            "--frames",
            "10..",
            "-o",
            whole.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success());
    let bytes = std::fs::read(&whole).unwrap();
    let to_end = articulate_traj::read_tracks(&mut &bytes[..], "whole.tracks").unwrap();
    assert_eq!(to_end.tracks.frames, 50);
    let first = |t: &articulate_traj::TrackSet| -> Vec<[f32; 2]> {
        t.tracks
            .iter()
            .filter(|t| t.first_frame == 0)
            .take(20)
            .map(|t| t.positions[0])
            .collect()
    };
    assert_eq!(first(&read.tracks), first(&to_end.tracks));
}

#[test]
fn bad_frame_ranges_are_refused() {
    let frames = scissors_frames();
    let dir = temp_dir("frame-range-bad");
    let out = dir.join("x.tracks");
    for (range, code) in [("40..10", 2), ("ten..20", 2), ("5", 2), ("100..", 1)] {
        let o = run(
            "articulate-track",
            &[
                frames.to_str().unwrap(),
                "--frames",
                range,
                "-o",
                out.to_str().unwrap(),
            ],
            None,
        );
        assert_eq!(
            o.status.code(),
            Some(code),
            "{range}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!out.exists(), "{range}: an output was written");
    }
}

/// The appearance test is on by default and `--no-monitor` turns it off (both recorded in the
/// tracks' provenance); with it the tracker loses more points, never fewer.
#[test]
fn monitor_is_recorded_and_loses_at_least_as_many_points() {
    let frames = scissors_frames();
    let dir = temp_dir("monitor");
    let lost = |extra: &[&str], name: &str| {
        let out = dir.join(name);
        let mut args = vec![
            frames.to_str().unwrap(),
            "--no-focus",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = run("articulate-track", &args, None);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        let read = articulate_traj::read_tracks(&mut &bytes[..], name).unwrap();
        let complete = read.tracks.complete().len();
        (read.tracks.header.params_json, complete)
    };
    let (plain_params, plain_complete) = lost(&["--no-monitor"], "plain.tracks");
    let (params, complete) = lost(&[], "monitor.tracks");
    assert!(
        plain_params.contains("\"min_appearance_correlation\":null"),
        "{plain_params}"
    );
    assert!(
        params.contains("\"min_appearance_correlation\":0.7"),
        "{params}"
    );
    assert!(complete <= plain_complete, "{complete} > {plain_complete}");
}
