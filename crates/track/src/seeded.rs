//! Tracking given points instead of detected ones (the closed loop follows the features of the
//! bodies it learned).

use articulate_traj::TrackPoint;

use crate::detect::cell_of;
use crate::{GrayImage, TrackError, Tracker, TrackerParams};

impl Tracker {
    /// Start tracking `points` (ids `0..points.len()` in order) from `first_frame` instead of
    /// detecting features. A point that is not finite or lies outside the image is an error.
    pub fn with_points(
        params: TrackerParams,
        first_frame: &GrayImage,
        points: &[[f32; 2]],
    ) -> Result<Tracker, TrackError> {
        Tracker::with_points_moving(params, first_frame, points, &vec![[0.0; 2]; points.len()])
    }

    /// [`Tracker::with_points`], with each point's expected motion into the next frame (pixels):
    /// the first step starts each point there ([`TrackerParams::predict_motion`]; it falls back
    /// to no motion when that attempt fails), so a motion larger than the pyramid reaches, such
    /// as a link a push turned while the manipulator hid it, can be followed when it is known
    /// roughly. `motions` must be as long as `points` and finite.
    pub fn with_points_moving(
        params: TrackerParams,
        first_frame: &GrayImage,
        points: &[[f32; 2]],
        motions: &[[f32; 2]],
    ) -> Result<Tracker, TrackError> {
        if motions.len() != points.len() {
            return Err(TrackError::Params(format!(
                "{} motions for {} points",
                motions.len(),
                points.len()
            )));
        }
        if let Some(i) = motions
            .iter()
            .position(|m| !(m[0].is_finite() && m[1].is_finite()))
        {
            return Err(TrackError::Params(format!("motion {i} is not finite")));
        }
        let (w, h) = (first_frame.width() as f32, first_frame.height() as f32);
        for (i, p) in points.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite())
                || p[0] < 0.0
                || p[1] < 0.0
                || p[0] > w - 1.0
                || p[1] > h - 1.0
            {
                return Err(TrackError::Params(format!(
                    "point {i} ({}, {}) is not inside the {w}x{h} image",
                    p[0], p[1]
                )));
            }
        }
        // No detection: the given points replace it.
        let mut t = Tracker::start(params, first_frame, false)?;
        t.record.points.clear();
        t.ids.clear();
        t.pos.clear();
        t.motion.clear();
        t.refs.clear();
        for c in t.cell_target.iter_mut() {
            *c = 0;
        }
        for (i, p) in points.iter().enumerate() {
            let c = cell_of(
                p[0],
                p[1],
                t.width as usize,
                t.height as usize,
                t.grid.0,
                t.grid.1,
            );
            t.cell_target[c] += 1;
            t.record
                .points
                .push(TrackPoint::tracked(i as u32, p[0], p[1]));
            t.ids.push(i as u32);
            t.pos.push(*p);
            let r = t.reference(t.prev.level(0), *p);
            t.refs.push(r);
        }
        t.next_id = points.len() as u32;
        t.motion = motions.to_vec();
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::BlobTexture;

    #[test]
    fn tracks_given_points() {
        let tex = BlobTexture::new(3, 0.0, 0.0, 128.0, 128.0, 40.0, 200.0);
        let a = tex.render(128, 128, |x, y| (x, y));
        // The texture moves by (+1.5, -0.5).
        let b = tex.render(128, 128, |x, y| (x - 1.5, y + 0.5));
        let pts = [[40.0f32, 40.0], [80.0, 70.0]];
        let mut t = Tracker::with_points(TrackerParams::default(), &a, &pts).unwrap();
        t.step(&b).unwrap();
        let alive: Vec<_> = t.alive().collect();
        assert_eq!(alive.len(), 2);
        for (id, p) in alive {
            let s = pts[id as usize];
            assert!(
                (p[0] - s[0] - 1.5).abs() < 0.1 && (p[1] - s[1] + 0.5).abs() < 0.1,
                "{id}: {p:?}"
            );
        }
        assert!(Tracker::with_points(TrackerParams::default(), &a, &[[f32::NAN, 1.0]]).is_err());
    }

    #[test]
    fn a_known_motion_beyond_the_pyramids_reach_is_followed() {
        let tex = BlobTexture::new(5, 0.0, 0.0, 480.0, 240.0, 40.0, 200.0);
        let a = tex.render(480, 240, |x, y| (x, y));
        // The texture moves by (+150, +4): more than four levels of a 21-px window reach.
        let b = tex.render(480, 240, |x, y| (x - 150.0, y - 4.0));
        let pts = [[100.0f32, 100.0], [160.0, 130.0], [220.0, 90.0]];
        let params = TrackerParams {
            min_appearance_correlation: None,
            ..TrackerParams::default()
        };
        // Known to a few pixels.
        let motions = [[147.0f32, 6.0]; 3];
        let mut t = Tracker::with_points_moving(params.clone(), &a, &pts, &motions).unwrap();
        t.step(&b).unwrap();
        let alive: Vec<_> = t.alive().collect();
        assert_eq!(alive.len(), 3, "{alive:?}");
        for (id, p) in alive {
            let s = pts[id as usize];
            assert!(
                (p[0] - s[0] - 150.0).abs() < 0.1 && (p[1] - s[1] - 4.0).abs() < 0.1,
                "{id}: {p:?}"
            );
        }
        // Without the motion the tracker does not find them there.
        let mut t = Tracker::with_points(params.clone(), &a, &pts).unwrap();
        t.step(&b).unwrap();
        let found = t
            .alive()
            .filter(|(id, p)| (p[0] - pts[*id as usize][0] - 150.0).abs() < 1.0)
            .count();
        assert_eq!(found, 0);
        assert!(Tracker::with_points_moving(params.clone(), &a, &pts, &motions[..2]).is_err());
        assert!(Tracker::with_points_moving(params, &a, &pts[..1], &[[f32::NAN, 0.0]]).is_err());
    }
}
