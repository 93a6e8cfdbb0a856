//! PNG and GIF output: what is written is what was drawn.

use draw::{save_gif, Canvas, Rgb};

fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("endonav-draw-{}-{name}", std::process::id()))
}

#[test]
fn png_round_trips_the_pixels() {
    let mut c = Canvas::new(37, 21, Rgb::new(0.2, 0.5, 0.9)).unwrap();
    c.disc([10.0, 10.0], 6.0, Rgb::new(0.9, 0.1, 0.1));
    c.line([0.0, 20.0], [36.0, 0.0], 2.0, Rgb::BLACK);
    let path = temp_path("round.png");
    c.save_png(&path).unwrap();
    let mut reader =
        png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()))
            .read_info()
            .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!((info.width, info.height), (37, 21));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(&buf[..info.buffer_size()], &c.to_rgb8()[..]);
    for (x, y) in [(0, 0), (10, 10), (18, 10), (36, 20)] {
        let i = 3 * (y * 37 + x) as usize;
        assert_eq!(buf[i..i + 3], c.pixel(x, y).unwrap().to_u8());
    }
}

#[test]
fn writing_into_a_missing_folder_is_an_error_naming_the_file() {
    let c = Canvas::new(4, 4, Rgb::WHITE).unwrap();
    let path = temp_path("no-such-dir").join("x.png");
    let err = c.save_png(&path).unwrap_err().to_string();
    assert!(err.contains("x.png"), "{err}");
}

#[test]
fn gif_round_trips_frames() {
    let mut frames = Vec::new();
    for k in 0..3 {
        let mut c = Canvas::new(60, 40, Rgb::WHITE).unwrap();
        c.disc([10.0 + 20.0 * k as f64, 20.0], 6.0, Rgb::BLACK);
        c.disc([50.0, 5.0], 3.0, Rgb::new(0.80, 0.15, 0.12));
        frames.push(c);
    }
    let path = temp_path("frames.gif");
    save_gif(&path, &frames, 130).unwrap();
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts
        .read_info(std::io::BufReader::new(std::fs::File::open(&path).unwrap()))
        .unwrap();
    let (w, h) = (dec.width() as usize, dec.height() as usize);
    assert_eq!((w, h), (60, 40));
    let mut decoded = Vec::new();
    while let Some(f) = dec.read_next_frame().unwrap() {
        assert_eq!(f.delay, 13);
        decoded.push(f.buffer.to_vec());
    }
    std::fs::remove_file(&path).ok();
    assert_eq!(decoded.len(), 3);
    let at = |f: &Vec<u8>, x: usize, y: usize| {
        [
            f[4 * (y * w + x)],
            f[4 * (y * w + x) + 1],
            f[4 * (y * w + x) + 2],
        ]
    };
    // The disc moved: frame 2 is black at x = 50, frame 0 is white there.
    assert_eq!(at(&decoded[2], 50, 20), [0, 0, 0]);
    assert_eq!(at(&decoded[0], 50, 20), [255, 255, 255]);
    // The palette keeps the side colour recognisably red.
    let red = at(&decoded[1], 50, 5);
    assert!(red[0] > 150 && red[1] < 80 && red[2] < 80, "{red:?}");
    assert!(save_gif(&path, &[], 100).is_err());
    let odd = Canvas::new(10, 10, Rgb::WHITE).unwrap();
    assert!(save_gif(&path, &[frames[0].clone(), odd], 100).is_err());
}
