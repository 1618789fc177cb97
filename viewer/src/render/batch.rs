//! Line and point batches: the only thing the renderer draws. Plain data in world coordinates,
//! colours in sRGB `[0, 1]`, sizes in pixels; built afresh every frame (immediate mode).

use bytemuck::{Pod, Zeroable};

/// An RGBA colour, sRGB, each channel in `[0, 1]`.
pub type Rgba = [f32; 4];

/// One line segment, world coordinates, drawn `width_px` wide.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Line {
    /// Start point.
    pub a: [f32; 3],
    /// Width in pixels.
    pub width_px: f32,
    /// End point.
    pub b: [f32; 3],
    /// Unused (keeps the GPU layout 16-byte aligned).
    pub pad: f32,
    /// Colour.
    pub color: Rgba,
}

/// One round point (a disc facing the camera), world coordinates, `size_px` across.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Point {
    /// Centre.
    pub position: [f32; 3],
    /// Diameter in pixels.
    pub size_px: f32,
    /// Colour.
    pub color: Rgba,
}

/// Everything one frame draws.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batches {
    /// Line segments.
    pub lines: Vec<Line>,
    /// Points, drawn over the lines.
    pub points: Vec<Point>,
}

impl Batches {
    /// Adds a segment.
    pub fn line(&mut self, a: [f32; 3], b: [f32; 3], width_px: f32, color: Rgba) {
        self.lines.push(Line {
            a,
            width_px,
            b,
            pad: 0.0,
            color,
        });
    }

    /// Adds a closed or open polyline.
    pub fn polyline(&mut self, points: &[[f32; 3]], closed: bool, width_px: f32, color: Rgba) {
        for pair in points.windows(2) {
            self.line(pair[0], pair[1], width_px, color);
        }
        if closed
            && points.len() > 2
            && let (Some(first), Some(last)) = (points.first(), points.last())
        {
            self.line(*last, *first, width_px, color);
        }
    }

    /// Adds a point.
    pub fn point(&mut self, position: [f32; 3], size_px: f32, color: Rgba) {
        self.points.push(Point {
            position,
            size_px,
            color,
        });
    }

    /// Removes everything, keeping the allocations.
    pub fn clear(&mut self) {
        self.lines.clear();
        self.points.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpu_layouts_are_16_byte_multiples() {
        assert_eq!(std::mem::size_of::<Line>(), 48);
        assert_eq!(std::mem::size_of::<Point>(), 32);
    }

    #[test]
    fn polylines_close_when_asked() {
        let mut b = Batches::default();
        let p = [[0.0; 3], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
        b.polyline(&p, false, 1.0, [1.0; 4]);
        assert_eq!(b.lines.len(), 2);
        b.clear();
        b.polyline(&p, true, 1.0, [1.0; 4]);
        assert_eq!(b.lines.len(), 3);
        assert_eq!(b.lines[2].b, p[0]);
    }
}
