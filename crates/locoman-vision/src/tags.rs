//! AprilTag families and the detector: the reference AprilTag 3 C library (through the
//! `apriltag` crate, which vendors and links it). Measured before choosing, on this AMD EPYC
//! 2-core VM: `apriltag` 0.4 builds in 12 s from a clean target (the C library with `cc`,
//! pre-generated bindings), where the pure-Rust `kornia-apriltag` pulls in the kornia image
//! stack and takes minutes (docs/teleop.md has both figures). The families' patterns, which the
//! synthetic renderer draws, come from the same library (`apriltag_to_image`), so that the tags
//! we draw are exactly the ones it decodes.
//!
//! Geometry of a tag of `size` (m, the edge of its outer black square, as AprilTag measures it):
//! its frame has the origin at the centre, `x` to the right of the printed pattern, `y` up it,
//! `z` out of its face. The detector's four corners ([`TagDetection::corners`]) are, in that
//! frame, [`TAG_CORNERS`] times `size / 2`.

use crate::camera::Pixel;
use crate::image::GrayImage;
use crate::VisionError;
use apriltag_sys as sys;
use serde::{Deserialize, Serialize};

/// A tag family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TagFamily {
    /// 36 bits, minimum Hamming distance 11, 587 codes: the usual choice.
    #[default]
    Tag36h11,
    /// 41 bits, distance 12, 2115 codes, data in the border ring (more corners for its size).
    TagStandard41h12,
    /// 25 bits, distance 9, 35 codes.
    Tag25h9,
}

/// The corners of a tag in its frame, in units of half its size, in the detector's order.
pub const TAG_CORNERS: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];

/// A tag's printed pattern: `cells × cells` cells, each black (0) or white (255), row 0 at the
/// top; the outer black square spans `black` cells, centred.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TagPattern {
    /// Cells a side, white border included.
    pub cells: usize,
    /// Cells a side of the black square whose edge is the tag's size.
    pub black: usize,
    /// The cells, row-major.
    pub data: Vec<u8>,
}

impl TagPattern {
    /// The pattern's grey level at tag-frame point `(x, y)` in units of half the tag's size
    /// (`±1` at the black square's edges); `None` outside the white border.
    pub fn level_at(&self, x: f64, y: f64) -> Option<u8> {
        let half = self.cells as f64 / self.black as f64;
        // Column from the left, row from the top, in cells.
        let c = (x + half) / (2.0 * half) * self.cells as f64;
        let r = (half - y) / (2.0 * half) * self.cells as f64;
        if c < 0.0 || r < 0.0 {
            return None;
        }
        let (c, r) = (c as usize, r as usize);
        (c < self.cells && r < self.cells).then(|| self.data[r * self.cells + c])
    }
}

/// A family's C handle, destroyed on drop.
struct FamilyHandle {
    ptr: *mut sys::apriltag_family_t,
    destroy: unsafe extern "C" fn(*mut sys::apriltag_family_t),
}

impl FamilyHandle {
    fn new(family: TagFamily) -> Result<Self, VisionError> {
        // SAFETY: the create functions allocate and fill a family, or return null.
        let (ptr, destroy): (_, unsafe extern "C" fn(_)) = unsafe {
            match family {
                TagFamily::Tag36h11 => (sys::tag36h11_create(), sys::tag36h11_destroy),
                TagFamily::TagStandard41h12 => (
                    sys::tagStandard41h12_create(),
                    sys::tagStandard41h12_destroy,
                ),
                TagFamily::Tag25h9 => (sys::tag25h9_create(), sys::tag25h9_destroy),
            }
        };
        if ptr.is_null() {
            return Err(VisionError::Detector(format!(
                "{family:?}: the C library made no family"
            )));
        }
        Ok(Self { ptr, destroy })
    }
}

impl Drop for FamilyHandle {
    fn drop(&mut self) {
        // SAFETY: `ptr` came from the matching create function and is destroyed once.
        unsafe { (self.destroy)(self.ptr) }
    }
}

impl TagFamily {
    /// How many codes (tag ids `0..count`) the family has.
    pub fn count(self) -> Result<usize, VisionError> {
        let f = FamilyHandle::new(self)?;
        // SAFETY: `f.ptr` is a valid family while `f` lives.
        Ok(unsafe { (*f.ptr).ncodes } as usize)
    }

    /// The printed pattern of tag `id`.
    pub fn pattern(self, id: u32) -> Result<TagPattern, VisionError> {
        let f = FamilyHandle::new(self)?;
        // SAFETY: `f.ptr` is a valid family while `f` lives; the id is checked against its
        // code count before `apriltag_to_image` (which asserts on it) is called; the image it
        // returns is read within its width, height and stride, then destroyed once.
        unsafe {
            let fam = &*f.ptr;
            if id >= fam.ncodes {
                return Err(VisionError::Tag {
                    family: self,
                    id,
                    reason: format!("the family has ids 0–{}", fam.ncodes - 1),
                });
            }
            let im = sys::apriltag_to_image(f.ptr, id as i32);
            if im.is_null() {
                return Err(VisionError::Detector("apriltag_to_image failed".into()));
            }
            let (w, h, stride) = (
                (*im).width as usize,
                (*im).height as usize,
                (*im).stride as usize,
            );
            let mut data = Vec::with_capacity(w * h);
            for r in 0..h {
                data.extend_from_slice(std::slice::from_raw_parts((*im).buf.add(r * stride), w));
            }
            sys::image_u8_destroy(im);
            Ok(TagPattern {
                cells: w,
                black: fam.width_at_border as usize,
                data,
            })
        }
    }
}

/// Where the detector puts the top-left pixel's centre, px: it counts from that pixel's
/// corner, where our camera model (as OpenCV) counts from its centre. Measured: rendered tags'
/// corners came back offset by (+0.48, +0.47) px on average before this correction.
const PIXEL_ORIGIN: f64 = 0.5;

/// One tag found in an image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagDetection {
    /// Its id in the family.
    pub id: u32,
    /// Its corners, px (the top-left pixel's centre at `(0, 0)`, as [`crate::camera`]), in the
    /// order of [`TAG_CORNERS`].
    pub corners: [Pixel; 4],
    /// The detector's decision margin (higher is surer).
    pub margin: f32,
    /// Bits corrected to decode it.
    pub hamming: u32,
}

/// The detector's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorSettings {
    /// Quads are found on the image decimated by this factor (decoding is at full size).
    pub decimate: f32,
    /// Gaussian blur (px) before finding quads; 0 for none.
    pub blur: f32,
    /// Threads of the C detector for one image.
    pub threads: u8,
    /// Detections with a lower decision margin are dropped.
    pub min_margin: f32,
    /// Bits the decoder may correct (at most 2 here: more lets noise decode as tags).
    pub max_hamming: u32,
}

impl Default for DetectorSettings {
    fn default() -> Self {
        Self {
            decimate: 1.0,
            blur: 0.0,
            threads: 1,
            min_margin: 20.0,
            max_hamming: 1,
        }
    }
}

/// The AprilTag detector for one family.
pub struct TagDetector {
    inner: apriltag::Detector,
    settings: DetectorSettings,
    /// The C library's image, reused while the size stays.
    buffer: Option<apriltag::Image>,
}

// SAFETY: the C detector (with its worker pool) and its image buffer are owned by this value
// alone and hold no thread-local state; AprilTag's detector may run on any thread, one call at
// a time, which `detect(&mut self)` ensures. Moving it to another thread is therefore sound
// (it stays `!Sync`).
unsafe impl Send for TagDetector {}

impl std::fmt::Debug for TagDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TagDetector")
            .field("settings", &self.settings)
            .finish()
    }
}

impl TagDetector {
    /// A detector of `family` with `settings`.
    pub fn new(family: TagFamily, settings: DetectorSettings) -> Result<Self, VisionError> {
        let f: apriltag::Family = match family {
            TagFamily::Tag36h11 => apriltag::Family::tag_36h11(),
            TagFamily::TagStandard41h12 => apriltag::Family::tag_standard_41h12(),
            TagFamily::Tag25h9 => apriltag::Family::tag_25h9(),
        };
        if !(settings.decimate >= 1.0 && settings.blur >= 0.0 && settings.threads >= 1) {
            return Err(VisionError::Detector(format!(
                "detector settings {settings:?}: decimate must be ≥ 1, blur ≥ 0, threads ≥ 1"
            )));
        }
        let mut inner = apriltag::DetectorBuilder::new()
            .add_family_bits(f, settings.max_hamming.min(2) as usize)
            .build()
            .map_err(|e| VisionError::Detector(e.to_string()))?;
        inner.set_decimation(settings.decimate);
        inner.set_sigma(settings.blur);
        inner.set_thread_number(settings.threads);
        inner.set_refine_edges(true);
        Ok(Self {
            inner,
            settings,
            buffer: None,
        })
    }

    /// The tags in `image`.
    pub fn detect(&mut self, image: &GrayImage) -> Result<Vec<TagDetection>, VisionError> {
        let fits = self
            .buffer
            .as_ref()
            .is_some_and(|b| b.width() == image.width && b.height() == image.height);
        if !fits {
            self.buffer = Some(
                apriltag::Image::zeros_with_alignment(
                    image.width,
                    image.height,
                    apriltag::image_buf::DEFAULT_ALIGNMENT_U8,
                )
                .map_err(|e| VisionError::Detector(e.to_string()))?,
            );
        }
        let buffer = self.buffer.as_mut().expect("made above");
        let stride = buffer.stride();
        let dst = buffer.as_slice_mut();
        for (r, row) in image.data.chunks_exact(image.width).enumerate() {
            dst[r * stride..r * stride + image.width].copy_from_slice(row);
        }
        let settings = self.settings;
        Ok(self
            .inner
            .detect(buffer)
            .into_iter()
            .filter(|d| {
                d.decision_margin() >= settings.min_margin
                    && d.hamming() as u32 <= settings.max_hamming
            })
            .map(|d| TagDetection {
                id: d.id() as u32,
                corners: d
                    .corners()
                    .map(|[u, v]| Pixel::new(u - PIXEL_ORIGIN, v - PIXEL_ORIGIN)),
                margin: d.decision_margin(),
                hamming: d.hamming() as u32,
            })
            .collect())
    }
}
