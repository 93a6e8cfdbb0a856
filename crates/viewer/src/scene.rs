//! A case's picture for the page: the lumen drawn once by anatomy's render layer (AP and
//! lateral panels with insertion arrows and numbered targets, as in `endonav anatomy
//! render`), and the numbers the page needs to draw devices onto it.
//!
//! Why pre-rendered: the angiogram-like shading (overlapping vessels darken like stacked
//! contrast) costs tens of milliseconds per picture; the page draws it once per case as a
//! background image and only the devices, target and tip path per frame.

use anatomy::render::{render_case, Projection, RenderOptions};
use anatomy::Case;

use crate::error::{Result, ViewerError};
use crate::protocol::{PanelInfo, SceneInfo, SideInfo};

/// Width of a scene picture, px (two panels of 700 px).
pub const SCENE_WIDTH_PX: u32 = 1400;

/// A rendered case: what the page is told, and the PNG it fetches.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Sent to the page.
    pub info: SceneInfo,
    /// The lumen picture.
    pub png: Vec<u8>,
}

fn arr(v: glam::DVec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// An RGB picture as PNG bytes (fast deflate, as `draw` writes its files).
fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// Render case `index` (report key `key`) at [`SCENE_WIDTH_PX`].
pub fn render_scene(index: usize, key: &str, case: &Case) -> Result<Scene> {
    let opts = RenderOptions {
        width_px: SCENE_WIDTH_PX,
        projections: vec![Projection::anterior_posterior(), Projection::lateral()],
        branch_labels: true,
        markers: true,
        annotations: false,
        title: None,
        ..RenderOptions::default()
    };
    let fig = render_case(case, &opts)?;
    let (w, h) = (fig.canvas.width(), fig.canvas.height());
    let png = encode_png(&fig.canvas.to_rgb8(), w, h).map_err(|e| ViewerError::Io {
        path: format!("<scene {key}.png>").into(),
        message: e.to_string(),
    })?;
    let panels = fig
        .panels
        .iter()
        .map(|p| {
            let (right, up, _) = p.projection.axes();
            PanelInfo {
                name: p.projection.name(),
                right: arr(right),
                up: arr(up),
                center_mm: p.center_mm,
                px_per_mm: p.px_per_mm,
                rect_px: [p.rect.x0, p.rect.y0, p.rect.width(), p.rect.height()],
            }
        })
        .collect();
    let sides = case
        .navigable_sides()
        .into_iter()
        .filter_map(|s| {
            let ins = case.insertion(s)?;
            Some(SideInfo {
                side: s,
                insertion_mm: arr(ins.point_mm),
                targets_mm: case.targets_on(s).iter().map(|t| arr(t.point_mm)).collect(),
            })
        })
        .collect();
    Ok(Scene {
        info: SceneInfo {
            case: index,
            key: key.to_string(),
            name: case.name.clone(),
            image: format!("/lumen/{index}.png"),
            width_px: w,
            height_px: h,
            panels,
            sides,
        },
        png,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_picture_shows_vessels_where_the_panels_say() {
        let case = anatomy::builtin_case("vasc01").unwrap();
        let s = render_scene(0, "vasc01", &case).unwrap();
        assert!(s.png.starts_with(b"\x89PNG"));
        assert_eq!(s.info.panels.len(), 2);
        assert_eq!(s.info.panels[0].name, "AP");
        let mut dec = png::Decoder::new(std::io::Cursor::new(&s.png[..]))
            .read_info()
            .unwrap();
        let mut rgb = vec![0; dec.output_buffer_size().unwrap()];
        let frame = dec.next_frame(&mut rgb).unwrap();
        assert_eq!(
            (frame.width, frame.height),
            (s.info.width_px, s.info.height_px)
        );
        assert_eq!(frame.color_type, png::ColorType::Rgb);
        let pixel = |x: u32, y: u32| {
            let i = 3 * (y * frame.width + x) as usize;
            [rgb[i], rgb[i + 1], rgb[i + 2]]
        };
        // The insertion point of each side lands on a vessel (darker than the white
        // background) in both panels, through the mapping the page uses.
        for side in &s.info.sides {
            for p in &s.info.panels {
                let d = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                let q = side.insertion_mm;
                let cx = p.rect_px[0] + 0.5 * p.rect_px[2];
                let cy = p.rect_px[1] + 0.5 * p.rect_px[3];
                let x = cx + (d(q, p.right) - p.center_mm[0]) * p.px_per_mm;
                let y = cy - (d(q, p.up) - p.center_mm[1]) * p.px_per_mm;
                let px = pixel(x as u32, y as u32);
                assert!(
                    px.iter().all(|&c| c < 235),
                    "{} {:?}: {px:?}",
                    p.name,
                    side.side
                );
            }
            assert_eq!(side.targets_mm.len(), anatomy::TARGETS_PER_SIDE);
        }
    }
}
