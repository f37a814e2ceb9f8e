//! Recording: the walks' contributions copied with their paths, and the explicit full
//! path (vertices and segments) rebuilt from a record.

use crate::camera::Projection;
use crate::scene::Scene;
use crate::transport::observer::{Contribution, Observer, PathVertex, VertexKind};

use super::{FullPath, Ov, Record, Recorder, Seg};

impl Observer for Recorder {
    const RECORD_PATHS: bool = true;

    fn contribution(&self, c: &Contribution) {
        let k = c.s + c.t - if c.technique.is_merge() { 2 } else { 1 };
        let mut counts = self.counts.lock().unwrap();
        let n = counts.entry((c.technique, k)).or_insert(0);
        if *n >= self.cap {
            return;
        }
        *n += 1;
        self.records.lock().unwrap().push(Record {
            technique: c.technique,
            s: c.s,
            t: c.t,
            weight: c.weight,
            light_path: c.light_path.to_vec(),
            camera_path: c.camera_path.to_vec(),
        });
    }
}

pub(super) fn ov(p: &PathVertex) -> Ov {
    let material = match p.kind {
        VertexKind::Surface { material } => Some(material),
        _ => None,
    };
    Ov {
        kind: p.kind,
        position: p.position,
        n_l: p.normal,
        n_c: p.normal,
        delta: p.delta,
        material,
        n_scatter: p.normal,
    }
}

/// Segment between two recorded vertices, from positions (or, for vertices at infinity,
/// the recorded direction).
pub(super) fn seg_between(scene: &Scene, a: &PathVertex, b: &PathVertex) -> Seg {
    let at_infinity = |p: &PathVertex| matches!(p.kind, VertexKind::Light { light } if !scene.lights[light as usize].is_finite());
    if at_infinity(a) {
        return Seg {
            dir: a.dir,
            dist: f32::INFINITY,
        };
    }
    if at_infinity(b) {
        return Seg {
            dir: -b.dir,
            dist: f32::INFINITY,
        };
    }
    if a.kind == VertexKind::Camera && scene.camera.projection == Projection::Orthographic {
        return Seg {
            dir: scene.camera.forward,
            dist: (b.position - a.position).dot(scene.camera.forward),
        };
    }
    if b.kind == VertexKind::Camera && scene.camera.projection == Projection::Orthographic {
        return Seg {
            dir: -scene.camera.forward,
            dist: (a.position - b.position).dot(scene.camera.forward),
        };
    }
    let d = b.position - a.position;
    let dist = d.length();
    Seg {
        dir: d / dist,
        dist,
    }
}

/// Builds the explicit full path of a record.
pub(super) fn full_path(scene: &Scene, r: &Record) -> FullPath {
    let mut v: Vec<Ov> = r.light_path.iter().map(ov).collect();
    // Segments a walk traced: the direction and distance it used.
    let mut seg: Vec<Seg> = r
        .light_path
        .iter()
        .skip(1)
        .map(|b| Seg {
            dir: b.in_dir,
            dist: b.in_dist,
        })
        .collect();
    let cam: Vec<&PathVertex> = r.camera_path.iter().rev().collect();
    let camera_segs: Vec<Seg> = cam
        .windows(2)
        .map(|w| Seg {
            dir: -w[0].in_dir,
            dist: w[0].in_dist,
        })
        .collect();
    if r.technique.is_merge() {
        // The merged vertex: light side from y_{s-1}, camera side and BSDF from z_{t-1}.
        let z = ov(cam[0]);
        let m = v.last_mut().unwrap();
        m.n_c = z.n_c;
        m.material = z.material;
        m.n_scatter = z.n_scatter;
        m.delta = false;
    } else {
        if let (Some(y), Some(z)) = (r.light_path.last(), cam.first()) {
            seg.push(seg_between(scene, y, z));
        }
        v.push(ov(cam[0]));
    }
    v.extend(cam[1..].iter().map(|p| ov(p)));
    seg.extend(camera_segs);
    // The ends of the two sub-paths are joined by evaluating their non-delta parts (a walk
    // may have scattered specularly there later, in another path).
    if let Some(i) = r.light_path.len().checked_sub(1) {
        v[i].delta = false;
    }
    let zi = v.len() - r.camera_path.len();
    v[zi].delta = false;
    FullPath { v, seg }
}
