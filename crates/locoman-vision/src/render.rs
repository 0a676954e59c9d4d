//! The synthetic rig: our own renderer of the tag-covered shells into each camera of a rig at
//! known poses, so that the pipeline's tests have ground truth. Written by hand because what it
//! must get right is the camera model, the same [`Camera`] the pose estimator inverts (its
//! distortion included), and a general renderer would bring its own.
//!
//! What it draws: every tag of every shell (its pattern with the white border, from the
//! family's own patterns, [`crate::tags::TagFamily::pattern`]) as a flat square, far tags
//! first, so nearer ones cover them; tags facing away from the camera are not drawn (the shells
//! are convex). Each pixel averages `supersample²` rays through it, so edges are anti-aliased
//! as a real sensor's are. Then, in order: the lighting (a gain, and a ramp across the image),
//! the occluders (grey rectangles: a hand or an arm in front of a camera), a Gaussian blur
//! (defocus, motion), and Gaussian sensor noise. Not drawn: the shells' plastic between the
//! tags, the operator's body (only the occluders stand for it).

use crate::camera::{Camera, Pixel};
use crate::image::GrayImage;
use crate::shell::ShellSet;
use crate::tags::TagPattern;
use crate::VisionError;
use locoman_model::spatial::{Se3, Vec3};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// How the synthetic images look.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSettings {
    /// Rays a pixel, per side.
    pub supersample: usize,
    /// The background's grey level.
    pub background: f64,
    /// A tag's black and white grey levels, before the lighting.
    pub black: f64,
    /// See `black`.
    pub white: f64,
    /// Lighting gain on everything.
    pub gain: f64,
    /// Lighting ramp: the gain grows by this fraction from the image's left edge to its right.
    pub ramp: f64,
    /// Gaussian blur, px (0: none).
    pub blur_px: f64,
    /// Sensor noise, grey levels (standard deviation).
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            supersample: 3,
            background: 110.0,
            black: 25.0,
            white: 225.0,
            gain: 1.0,
            ramp: 0.0,
            blur_px: 0.5,
            noise: 2.0,
            seed: 1,
        }
    }
}

/// A grey rectangle in front of a camera: `[u0, v0, u1, v1]`, px, and its grey level.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Occluder {
    /// The rectangle, px.
    pub rect: [f64; 4],
    /// Its grey level.
    pub level: f64,
}

/// The tag patterns of a shell set, made once.
#[derive(Debug, Clone)]
pub struct Patterns {
    by_id: HashMap<u32, TagPattern>,
}

impl Patterns {
    /// The patterns of every tag of `shells`.
    pub fn of(shells: &ShellSet) -> Result<Self, VisionError> {
        let mut by_id = HashMap::new();
        for s in &shells.shells {
            for t in &s.tags {
                by_id.insert(t.id, s.family.pattern(t.id)?);
            }
        }
        Ok(Self { by_id })
    }
}

/// A tag to draw: its pattern, its frame in the world, its half size (m) and depth.
struct Quad<'a> {
    pattern: &'a TagPattern,
    world_from_tag: Se3,
    half: f64,
    depth: f64,
}

/// Renders what `camera` sees of `shells` at `poses` (the world pose of each shell, `None`: not
/// in the scene), with `occluders`; `frame` varies the noise from frame to frame.
pub fn render(
    camera: &Camera,
    shells: &ShellSet,
    poses: &[Option<Se3>],
    patterns: &Patterns,
    settings: &RenderSettings,
    occluders: &[Occluder],
    frame: u64,
) -> GrayImage {
    let [w, h] = camera.resolution.map(|n| n as usize);
    let mut acc = vec![settings.background; w * h];
    let eye = camera.world_from_camera.translation;
    let mut quads = Vec::new();
    for (shell, pose) in shells.shells.iter().zip(poses) {
        let Some(pose) = pose else { continue };
        for t in &shell.tags {
            let world_from_tag = *pose * t.shell_from_tag;
            let normal = world_from_tag.rotation * Vec3::z();
            let to_eye = eye - world_from_tag.translation;
            if normal.dot(&to_eye) <= 0.0 {
                continue;
            }
            let Some(pattern) = patterns.by_id.get(&t.id) else {
                continue;
            };
            quads.push(Quad {
                pattern,
                world_from_tag,
                half: t.size / 2.0,
                depth: to_eye.norm(),
            });
        }
    }
    quads.sort_by(|a, b| b.depth.total_cmp(&a.depth));
    let n = settings.supersample.max(1);
    let weight = 1.0 / (n * n) as f64;
    for q in &quads {
        // The pattern's extent, white border included, in units of half the tag's size.
        let extent = q.pattern.cells as f64 / q.pattern.black as f64;
        let corners = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]].map(|[a, b]| {
            q.world_from_tag
                .act_point(&Vec3::new(a * extent * q.half, b * extent * q.half, 0.0))
        });
        let pixels: Option<Vec<Pixel>> = corners.iter().map(|c| camera.project(c)).collect();
        let Some(pixels) = pixels else { continue };
        let lo_u = pixels
            .iter()
            .map(|p| p.x)
            .fold(f64::INFINITY, f64::min)
            .floor()
            - 1.0;
        let hi_u = pixels
            .iter()
            .map(|p| p.x)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
            + 1.0;
        let lo_v = pixels
            .iter()
            .map(|p| p.y)
            .fold(f64::INFINITY, f64::min)
            .floor()
            - 1.0;
        let hi_v = pixels
            .iter()
            .map(|p| p.y)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
            + 1.0;
        let (u0, u1) = (
            lo_u.max(0.0) as usize,
            (hi_u.min(w as f64 - 1.0)).max(0.0) as usize,
        );
        let (v0, v1) = (
            lo_v.max(0.0) as usize,
            (hi_v.min(h as f64 - 1.0)).max(0.0) as usize,
        );
        if lo_u > w as f64 || lo_v > h as f64 || hi_u < 0.0 || hi_v < 0.0 {
            continue;
        }
        let r_tw = q.world_from_tag.rotation.transpose();
        let origin = q.world_from_tag.translation;
        let normal = q.world_from_tag.rotation * Vec3::z();
        for v in v0..=v1 {
            for u in u0..=u1 {
                let (mut covered, mut sum) = (0.0, 0.0);
                for sv in 0..n {
                    for su in 0..n {
                        let px = Pixel::new(
                            u as f64 - 0.5 + (su as f64 + 0.5) / n as f64,
                            v as f64 - 0.5 + (sv as f64 + 0.5) / n as f64,
                        );
                        let Some((o, d)) = camera.ray(px) else {
                            continue;
                        };
                        let along = d.dot(&normal);
                        if along.abs() < 1e-12 {
                            continue;
                        }
                        let t = (origin - o).dot(&normal) / along;
                        if t <= 0.0 {
                            continue;
                        }
                        let local = r_tw * (o + d * t - origin);
                        if let Some(level) = q.pattern.level_at(local.x / q.half, local.y / q.half)
                        {
                            covered += weight;
                            let shade = if level > 127 {
                                settings.white
                            } else {
                                settings.black
                            };
                            sum += weight * shade;
                        }
                    }
                }
                if covered > 0.0 {
                    let a = &mut acc[v * w + u];
                    *a = *a * (1.0 - covered) + sum;
                }
            }
        }
    }
    // Lighting.
    for v in 0..h {
        for u in 0..w {
            let g = settings.gain * (1.0 + settings.ramp * (u as f64 / w as f64));
            acc[v * w + u] *= g;
        }
    }
    for o in occluders {
        let [a, b, c, d] = o.rect;
        let (u0, u1) = (a.max(0.0) as usize, (c.min(w as f64)).max(0.0) as usize);
        let (v0, v1) = (b.max(0.0) as usize, (d.min(h as f64)).max(0.0) as usize);
        for v in v0..v1 {
            for u in u0..u1 {
                acc[v * w + u] = o.level;
            }
        }
    }
    if settings.blur_px > 0.0 {
        gaussian_blur(&mut acc, w, h, settings.blur_px);
    }
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(
        settings.seed ^ frame.wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    let data = acc
        .iter()
        .map(|&x| {
            let noise = if settings.noise > 0.0 {
                let u1: f64 = rng.random_range(f64::EPSILON..1.0);
                let u2: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                settings.noise * (-2.0 * u1.ln()).sqrt() * u2.cos()
            } else {
                0.0
            };
            (x + noise).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    GrayImage {
        width: w,
        height: h,
        data,
    }
}

/// Separable Gaussian blur of a `w × h` float image, in place (edges clamped).
fn gaussian_blur(img: &mut [f64], w: usize, h: usize, sigma: f64) {
    let r = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-r..=r)
        .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
    let mut tmp = vec![0.0; w * h];
    for v in 0..h {
        for u in 0..w {
            tmp[v * w + u] = kernel
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    let uu = (u as isize + k as isize - r).clamp(0, w as isize - 1) as usize;
                    c * img[v * w + uu]
                })
                .sum();
        }
    }
    for v in 0..h {
        for u in 0..w {
            img[v * w + u] = kernel
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    let vv = (v as isize + k as isize - r).clamp(0, h as isize - 1) as usize;
                    c * tmp[vv * w + u]
                })
                .sum();
        }
    }
}
