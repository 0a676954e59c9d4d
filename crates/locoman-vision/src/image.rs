//! Grey images (8 bit, row-major) and their files: binary PGM (`P5`), the format a replay
//! folder holds. Written by hand: PGM is a one-line header over the raw bytes, and the
//! replay needs nothing else.

use crate::VisionError;
use std::path::Path;

/// An 8-bit grey image, row-major, `width × height` bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayImage {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// The pixels, row after row.
    pub data: Vec<u8>,
}

impl GrayImage {
    /// A `width × height` image of one grey level.
    pub fn filled(width: usize, height: usize, level: u8) -> Self {
        Self {
            width,
            height,
            data: vec![level; width * height],
        }
    }

    /// The pixel at column `u`, row `v`.
    pub fn get(&self, u: usize, v: usize) -> u8 {
        self.data[v * self.width + u]
    }

    /// The image as binary PGM.
    pub fn to_pgm(&self) -> Vec<u8> {
        let mut out = format!("P5\n{} {}\n255\n", self.width, self.height).into_bytes();
        out.extend_from_slice(&self.data);
        out
    }

    /// Parses binary PGM (8 bit; comments allowed in the header).
    pub fn from_pgm(bytes: &[u8]) -> Result<Self, String> {
        let mut fields = Vec::new();
        let mut k = 0;
        while fields.len() < 4 {
            while k < bytes.len() && bytes[k].is_ascii_whitespace() {
                k += 1;
            }
            if k < bytes.len() && bytes[k] == b'#' {
                while k < bytes.len() && bytes[k] != b'\n' {
                    k += 1;
                }
                continue;
            }
            let start = k;
            while k < bytes.len() && !bytes[k].is_ascii_whitespace() {
                k += 1;
            }
            if start == k {
                return Err("the PGM header ends early".into());
            }
            fields.push(String::from_utf8_lossy(&bytes[start..k]).into_owned());
        }
        if fields[0] != "P5" {
            return Err(format!(
                "not a binary PGM (magic {:?}, expected P5)",
                fields[0]
            ));
        }
        let number = |s: &str| {
            s.parse::<usize>()
                .map_err(|_| format!("PGM header field {s:?} is not a number"))
        };
        let (width, height, max) = (
            number(&fields[1])?,
            number(&fields[2])?,
            number(&fields[3])?,
        );
        if max != 255 || width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(format!(
                "PGM of {width} × {height} with maximum {max}: only 8-bit images up to 16384 px a side are read"
            ));
        }
        let data = bytes
            .get(k + 1..k + 1 + width * height)
            .ok_or_else(|| format!("the PGM holds fewer than its {width} × {height} pixels"))?;
        Ok(Self {
            width,
            height,
            data: data.to_vec(),
        })
    }

    /// Reads a PGM file.
    pub fn read(path: &Path) -> Result<Self, VisionError> {
        let bytes = std::fs::read(path).map_err(|e| VisionError::Io {
            path: path.into(),
            reason: e.to_string(),
        })?;
        Self::from_pgm(&bytes).map_err(|reason| VisionError::Image {
            path: path.into(),
            reason,
        })
    }

    /// Writes a PGM file.
    pub fn write(&self, path: &Path) -> Result<(), VisionError> {
        std::fs::write(path, self.to_pgm()).map_err(|e| VisionError::Io {
            path: path.into(),
            reason: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pgm_round_trips_and_bad_files_are_named() {
        let mut im = GrayImage::filled(5, 3, 7);
        im.data[4] = 200;
        let back = GrayImage::from_pgm(&im.to_pgm()).unwrap();
        assert_eq!(back, im);
        let commented = b"P5\n# made by hand\n2 1\n255\n\x01\x02";
        assert_eq!(GrayImage::from_pgm(commented).unwrap().data, vec![1, 2]);
        assert!(GrayImage::from_pgm(b"P2\n2 1\n255\n1 2")
            .unwrap_err()
            .contains("P5"));
        assert!(GrayImage::from_pgm(b"P5\n2 2\n255\n\x01")
            .unwrap_err()
            .contains("fewer"));
        assert!(GrayImage::from_pgm(b"P5\n2 2\n65535\n")
            .unwrap_err()
            .contains("8-bit"));
    }
}
