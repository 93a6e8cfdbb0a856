//! Pixel-space geometry: rectangles and text anchors (x right, y down, px).

/// An axis-aligned rectangle in pixel coordinates (x right, y down), `x0 ≤ x1`, `y0 ≤ y1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left edge, px.
    pub x0: f64,
    /// Top edge, px.
    pub y0: f64,
    /// Right edge, px.
    pub x1: f64,
    /// Bottom edge, px.
    pub y1: f64,
}

impl Rect {
    /// A rectangle from its top-left corner and size, px.
    pub fn from_xywh(x: f64, y: f64, w: f64, h: f64) -> Rect {
        Rect {
            x0: x,
            y0: y,
            x1: x + w.max(0.0),
            y1: y + h.max(0.0),
        }
    }

    /// Width, px.
    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    /// Height, px.
    pub fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// Centre, px.
    pub fn center(&self) -> [f64; 2] {
        [0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)]
    }

    /// True when the rectangles overlap (touching edges do not count).
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// True when `o` lies entirely inside `self`.
    pub fn contains_rect(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }

    /// True when the point lies inside (edges included).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.x0 && p[0] <= self.x1 && p[1] >= self.y0 && p[1] <= self.y1
    }

    /// The rectangle grown by `d` px on every side (shrunk for negative `d`).
    pub fn inflate(&self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: (self.x1 + d).max(self.x0 - d),
            y1: (self.y1 + d).max(self.y0 - d),
        }
    }

    /// The overlap of two rectangles (empty rectangles have zero width or height).
    pub fn intersection(&self, o: &Rect) -> Rect {
        let x0 = self.x0.max(o.x0);
        let y0 = self.y0.max(o.y0);
        Rect {
            x0,
            y0,
            x1: self.x1.min(o.x1).max(x0),
            y1: self.y1.min(o.y1).max(y0),
        }
    }

    /// The point of the rectangle closest to `p`.
    pub fn closest_point(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0].clamp(self.x0, self.x1), p[1].clamp(self.y0, self.y1)]
    }
}

/// Which point of a text's bounding box sits at the given position.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Anchor {
    /// Top-left corner.
    #[default]
    TopLeft,
    /// Middle of the top edge.
    Top,
    /// Top-right corner.
    TopRight,
    /// Middle of the left edge.
    Left,
    /// Centre.
    Center,
    /// Middle of the right edge.
    Right,
    /// Bottom-left corner.
    BottomLeft,
    /// Middle of the bottom edge.
    Bottom,
    /// Bottom-right corner.
    BottomRight,
}

impl Anchor {
    /// Fractions (of width, of height) from the box's top-left corner to the anchor.
    pub(crate) fn fractions(self) -> (f64, f64) {
        match self {
            Anchor::TopLeft => (0.0, 0.0),
            Anchor::Top => (0.5, 0.0),
            Anchor::TopRight => (1.0, 0.0),
            Anchor::Left => (0.0, 0.5),
            Anchor::Center => (0.5, 0.5),
            Anchor::Right => (1.0, 0.5),
            Anchor::BottomLeft => (0.0, 1.0),
            Anchor::Bottom => (0.5, 1.0),
            Anchor::BottomRight => (1.0, 1.0),
        }
    }

    /// The anchor that puts a label on the side of its position pointed to by `offset`
    /// (e.g. an offset to the right gives [`Anchor::Left`]); zero offset gives the centre.
    pub fn away_from(offset: [f64; 2]) -> Anchor {
        let [dx, dy] = offset;
        if dx.hypot(dy) < 1e-9 {
            return Anchor::Center;
        }
        // Eight sectors of 45°, starting at "to the right".
        let a = dy.atan2(dx).to_degrees(); // y down: +90° is below
        let k = (((a + 360.0 + 22.5) % 360.0) / 45.0) as usize;
        [
            Anchor::Left,
            Anchor::TopLeft,
            Anchor::Top,
            Anchor::TopRight,
            Anchor::Right,
            Anchor::BottomRight,
            Anchor::Bottom,
            Anchor::BottomLeft,
        ][k.min(7)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rect_operations() {
        let a = Rect::from_xywh(0.0, 0.0, 10.0, 10.0);
        let b = Rect::from_xywh(5.0, 5.0, 10.0, 10.0);
        assert!(a.intersects(&b));
        assert!(
            !a.intersects(&Rect::from_xywh(10.0, 0.0, 5.0, 5.0)),
            "touching only"
        );
        let i = a.intersection(&b);
        assert_eq!((i.x0, i.y0, i.x1, i.y1), (5.0, 5.0, 10.0, 10.0));
        assert!(a.contains_rect(&a.inflate(-1.0)) && !a.contains_rect(&a.inflate(1.0)));
        assert_eq!(a.closest_point([20.0, -3.0]), [10.0, 0.0]);
        assert_eq!(Rect::from_xywh(0.0, 0.0, -5.0, 2.0).width(), 0.0);
    }

    #[test]
    fn labels_point_away_from_their_offset() {
        assert_eq!(Anchor::away_from([5.0, 0.0]), Anchor::Left);
        assert_eq!(Anchor::away_from([0.0, 5.0]), Anchor::Top); // below: y grows down
        assert_eq!(Anchor::away_from([-5.0, -5.0]), Anchor::BottomRight);
        assert_eq!(Anchor::away_from([0.0, 0.0]), Anchor::Center);
    }
}
