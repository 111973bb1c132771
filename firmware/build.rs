//! Puts the memory map where cortex-m-rt's `link.x` finds it (the 128 KiB
//! DTCM for the streaming pipeline, the 1 MiB AXI SRAM for the whole-frame
//! one), and decodes the fixture frame the firmware streams from flash into
//! raw RGB.
use std::path::PathBuf;

const FRAME: &str = "../fixtures/frames/robots_near_320x240.png";

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("OUT_DIR"));
    let memory = if std::env::var_os("CARGO_FEATURE_WHOLE_FRAME").is_some() {
        "memory-axi.x"
    } else {
        "memory-dtcm.x"
    };
    std::fs::copy(memory, out.join("memory.x")).expect("copy the memory map");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory-axi.x");
    println!("cargo:rerun-if-changed=memory-dtcm.x");

    let file = std::fs::File::open(FRAME).expect("open the fixture frame");
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().expect("read the frame's header");
    let mut pixels = vec![0; reader.output_buffer_size().expect("frame size")];
    let info = reader.next_frame(&mut pixels).expect("decode the frame");
    assert_eq!(
        (info.width, info.height, info.color_type),
        (320, 240, png::ColorType::Rgb),
        "the firmware's frame must be 320x240 RGB"
    );
    std::fs::write(out.join("frame.rgb"), &pixels[..info.buffer_size()]).expect("write the frame");
    println!("cargo:rerun-if-changed={FRAME}");
}
