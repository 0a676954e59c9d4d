//! Tag-covered shells from TOML: each shell is a rigid body the operator wears (a palm, a
//! thumb, the torso), its faces covered with grids of AprilTags. A shell's frame is its own
//! (documented in each shipped file); a tag's frame has `x` to the right of its printed
//! pattern, `y` up it and `z` out of its face ([`crate::tags`]).
//!
//! ```toml
//! name = "right_palm"
//! part = "right_palm"          # torso, right_palm, right_thumb, left_palm or left_thumb
//! family = "tag36h11"          # optional (the default)
//!
//! [[face]]                     # a planar face with a grid of tags
//! center = [0.0, 0.0, 0.025]   # the grid's centre on the face, m (shell frame)
//! normal = [0.0, 0.0, 1.0]     # out of the face
//! up = [1.0, 0.0, 0.0]         # the tags' up (y), in the face's plane
//! size = 0.035                 # each tag's black square, m
//! grid = [2, 2]                # columns (along the tags' x) and rows (along y)
//! pitch = 0.045                # centre to centre, m
//! first_id = 10                # ids row by row from the top-left
//! ```

use crate::tags::{TagFamily, TAG_CORNERS};
use crate::{config_error as bad, VisionError};
use locoman_model::spatial::{Mat3, Se3, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

/// Which part of the operator a shell is worn on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyPart {
    /// The torso (chest).
    Torso,
    /// The back of the right hand.
    RightPalm,
    /// The right thumb.
    RightThumb,
    /// The back of the left hand.
    LeftPalm,
    /// The left thumb.
    LeftThumb,
}

impl BodyPart {
    /// Every part, in the order of [`ShellSet::builtin`].
    pub const ALL: [BodyPart; 5] = [
        BodyPart::Torso,
        BodyPart::RightPalm,
        BodyPart::RightThumb,
        BodyPart::LeftPalm,
        BodyPart::LeftThumb,
    ];
}

/// A face of a shell file: a grid of tags.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Face {
    /// The grid's centre, m (shell frame).
    pub center: [f64; 3],
    /// The outward normal.
    pub normal: [f64; 3],
    /// The tags' up direction, in the face's plane.
    pub up: [f64; 3],
    /// Each tag's size (its black square's edge), m.
    pub size: f64,
    /// Columns and rows.
    pub grid: [usize; 2],
    /// Centre-to-centre distance, m.
    pub pitch: f64,
    /// The first (top-left) tag's id.
    pub first_id: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShellFile {
    name: String,
    part: BodyPart,
    #[serde(default)]
    family: TagFamily,
    #[serde(rename = "face")]
    faces: Vec<Face>,
}

/// One tag on a shell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellTag {
    /// Its id.
    pub id: u32,
    /// Its size, m.
    pub size: f64,
    /// Its frame in the shell's.
    pub shell_from_tag: Se3,
    /// Its four corners in the shell frame, m, in the detector's order.
    pub corners: [Vec3; 4],
}

/// A shell: its tags.
#[derive(Debug, Clone, PartialEq)]
pub struct Shell {
    /// Name.
    pub name: String,
    /// Where it is worn.
    pub part: BodyPart,
    /// Its tags' family.
    pub family: TagFamily,
    /// Its tags.
    pub tags: Vec<ShellTag>,
}

impl Shell {
    /// The box around the shell's tags, for drawing it: its centre in the shell frame (m) and
    /// its half sizes along the shell's axes (m, at least 5 mm).
    pub fn outline(&self) -> (Vec3, [f64; 3]) {
        let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
        for c in self.tags.iter().flat_map(|t| t.corners.iter()) {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        let half = (hi - lo) / 2.0;
        (
            (lo + hi) / 2.0,
            [half.x, half.y, half.z].map(|h| h.max(0.005)),
        )
    }

    /// Parses a shell file's text.
    pub fn from_toml(text: &str) -> Result<Self, VisionError> {
        let file: ShellFile = toml::from_str(text).map_err(|e| bad("shell", e.to_string()))?;
        let what = format!("shell `{}`", file.name);
        let count = file.family.count()? as u32;
        let mut tags = Vec::new();
        for (k, f) in file.faces.iter().enumerate() {
            let face = format!("{what} face {k}");
            let finite = f
                .center
                .iter()
                .chain(&f.normal)
                .chain(&f.up)
                .all(|x| x.is_finite());
            let positive = |x: f64| x > 0.0 && x.is_finite();
            if !(finite && positive(f.size) && positive(f.pitch)) {
                return Err(bad(
                    face,
                    "center, normal, up must be finite, size and pitch positive",
                ));
            }
            let n = Vec3::from(f.normal)
                .try_normalize(1e-9)
                .ok_or_else(|| bad(&face, "the normal is zero"))?;
            let u = Vec3::from(f.up);
            let y = (u - n * u.dot(&n))
                .try_normalize(1e-6)
                .ok_or_else(|| bad(&face, "up must not be along the normal"))?;
            let x = y.cross(&n);
            if f.grid.iter().any(|&g| g == 0 || g > 16) {
                return Err(bad(face, format!("grid {:?} must be 1–16 a side", f.grid)));
            }
            if f.pitch < f.size {
                return Err(bad(
                    face,
                    format!(
                        "pitch {} m is less than the tag size {} m: tags overlap",
                        f.pitch, f.size
                    ),
                ));
            }
            let rotation = Mat3::from_columns(&[x, y, n]);
            let [cols, rows] = f.grid;
            for r in 0..rows {
                for c in 0..cols {
                    let id = f.first_id + (r * cols + c) as u32;
                    if id >= count {
                        return Err(bad(
                            face,
                            format!("tag id {id} is beyond the family's {count} codes"),
                        ));
                    }
                    let along = (c as f64 - (cols as f64 - 1.0) / 2.0) * f.pitch;
                    let above = ((rows as f64 - 1.0) / 2.0 - r as f64) * f.pitch;
                    let centre = Vec3::from(f.center) + x * along + y * above;
                    let shell_from_tag = Se3::new(rotation, centre);
                    let corners = TAG_CORNERS.map(|[a, b]| {
                        shell_from_tag.act_point(&Vec3::new(
                            a * f.size / 2.0,
                            b * f.size / 2.0,
                            0.0,
                        ))
                    });
                    tags.push(ShellTag {
                        id,
                        size: f.size,
                        shell_from_tag,
                        corners,
                    });
                }
            }
        }
        if tags.is_empty() {
            return Err(bad(what, "it has no [[face]]"));
        }
        for (k, t) in tags.iter().enumerate() {
            if tags[..k].iter().any(|o| o.id == t.id) {
                return Err(bad(&what, format!("tag id {} is used twice", t.id)));
            }
        }
        Ok(Self {
            name: file.name,
            part: file.part,
            family: file.family,
            tags,
        })
    }

    /// Reads a shell file.
    pub fn from_file(path: &Path) -> Result<Self, VisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| VisionError::Io {
            path: path.into(),
            reason: e.to_string(),
        })?;
        Self::from_toml(&text)
    }
}

/// The shells the operator wears, with the tag-id lookup.
#[derive(Debug, Clone, PartialEq)]
pub struct ShellSet {
    /// The shells.
    pub shells: Vec<Shell>,
    /// Tag id → (shell index, tag index in the shell).
    by_id: HashMap<u32, (usize, usize)>,
    /// The family all of them use.
    pub family: TagFamily,
}

impl ShellSet {
    /// A set of shells: one family, each tag id on one shell only, one shell a body part.
    pub fn new(shells: Vec<Shell>) -> Result<Self, VisionError> {
        let family = shells.first().map_or(TagFamily::default(), |s| s.family);
        let mut by_id = HashMap::new();
        for (k, s) in shells.iter().enumerate() {
            if s.family != family {
                return Err(bad(
                    "shells",
                    format!(
                        "`{}` uses {:?}, the others {family:?}: one detector, one family",
                        s.name, s.family
                    ),
                ));
            }
            if shells[..k]
                .iter()
                .any(|o| o.part == s.part || o.name == s.name)
            {
                return Err(bad(
                    "shells",
                    format!(
                        "`{}`: two shells for {:?} (or the same name twice)",
                        s.name, s.part
                    ),
                ));
            }
            for (j, t) in s.tags.iter().enumerate() {
                if let Some((other, _)) = by_id.insert(t.id, (k, j)) {
                    return Err(bad(
                        "shells",
                        format!(
                            "tag id {} is on `{}` and `{}`",
                            t.id, shells[other].name, s.name
                        ),
                    ));
                }
            }
        }
        Ok(Self {
            shells,
            by_id,
            family,
        })
    }

    /// The paper's five shells, shipped in `assets/vision/shells/`.
    pub fn builtin() -> Self {
        let texts = [
            include_str!("../../../assets/vision/shells/torso.toml"),
            include_str!("../../../assets/vision/shells/right_palm.toml"),
            include_str!("../../../assets/vision/shells/right_thumb.toml"),
            include_str!("../../../assets/vision/shells/left_palm.toml"),
            include_str!("../../../assets/vision/shells/left_thumb.toml"),
        ];
        let shells = texts
            .iter()
            .map(|t| Shell::from_toml(t).expect("the shipped shells are valid (tested)"))
            .collect();
        Self::new(shells).expect("the shipped shells are one set (tested)")
    }

    /// Where tag `id` is: its shell's index and the tag.
    pub fn tag(&self, id: u32) -> Option<(usize, &ShellTag)> {
        self.by_id
            .get(&id)
            .map(|&(s, t)| (s, &self.shells[s].tags[t]))
    }

    /// The index of the shell worn on `part`.
    pub fn index_of(&self, part: BodyPart) -> Option<usize> {
        self.shells.iter().position(|s| s.part == part)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_shells_are_one_set_and_their_tags_lie_on_their_faces() {
        let set = ShellSet::builtin();
        assert_eq!(set.shells.len(), 5);
        for part in BodyPart::ALL {
            assert!(set.index_of(part).is_some(), "{part:?}");
        }
        for s in &set.shells {
            for t in &s.tags {
                // Square, of the tag's size, counter-clockwise seen from outside (+z).
                let c = &t.corners;
                for k in 0..4 {
                    let side = (c[(k + 1) % 4] - c[k]).norm();
                    assert!((side - t.size).abs() < 1e-12, "{} tag {}", s.name, t.id);
                }
                let n = (c[1] - c[0]).cross(&(c[2] - c[1]));
                assert!(n.normalize().dot(&(t.shell_from_tag.rotation * Vec3::z())) > 0.999);
            }
        }
    }

    #[test]
    fn bad_shells_name_the_problem() {
        let face = |up: &str, pitch: f64, first_id: u32| {
            format!("name = \"s\"\npart = \"torso\"\n[[face]]\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nup = {up}\nsize = 0.03\ngrid = [2, 1]\npitch = {pitch}\nfirst_id = {first_id}\n")
        };
        let good = Shell::from_toml(&face("[1.0, 0.0, 0.0]", 0.04, 0)).unwrap();
        assert_eq!(good.tags.len(), 2);
        let e = Shell::from_toml(&face("[0.0, 0.0, 1.0]", 0.04, 0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("up must not"), "{e}");
        let e = Shell::from_toml(&face("[1.0, 0.0, 0.0]", 0.02, 0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("overlap"), "{e}");
        let e = Shell::from_toml(&face("[1.0, 0.0, 0.0]", 0.04, 586))
            .unwrap_err()
            .to_string();
        assert!(e.contains("587") && e.contains("beyond"), "{e}");
        let e = Shell::from_toml(&format!("{}colour = 1\n", face("[1.0, 0.0, 0.0]", 0.04, 0)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("colour"), "{e}");
        let mut other = good.clone();
        other.name = "t".into();
        let e = ShellSet::new(vec![good.clone(), other.clone()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("two shells"), "{e}");
        other.part = BodyPart::LeftPalm;
        let e = ShellSet::new(vec![good, other]).unwrap_err().to_string();
        assert!(e.contains("tag id 0"), "{e}");
    }
}
