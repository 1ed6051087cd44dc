//! `map_server` maps: the input is a YAML text and a PGM image, split at the first zero
//! byte. Whatever they hold, parsing and decoding return an error or a map whose YAML and
//! image write back and read again to the same values. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::grid::GridGeometry;
use sogm_core::grid::ros::{MapServerYaml, decode_pgm, encode_pgm, occupancy_from_pixels};

fuzz_target!(|data: &[u8]| {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let (text, image) = (&data[..split], data.get(split + 1..).unwrap_or(&[]));
    let yaml = std::str::from_utf8(text)
        .ok()
        .and_then(|t| MapServerYaml::parse(t).ok());
    if let Some(yaml) = &yaml {
        let again = MapServerYaml::parse(&yaml.to_yaml()).expect("written YAML parses");
        // NaN never equals itself; compare the text instead.
        assert_eq!(again.to_yaml(), yaml.to_yaml());
    }
    let Ok((width, height, pixels)) = decode_pgm(image) else {
        return;
    };
    assert_eq!(pixels.len(), width * height);
    assert_eq!(
        decode_pgm(&encode_pgm(width, height, &pixels)).expect("written PGM decodes"),
        (width, height, pixels.clone())
    );
    if let Some(yaml) = yaml {
        let occupancy =
            occupancy_from_pixels(width, height, &pixels, &yaml).expect("decoded sizes agree");
        assert_eq!(occupancy.len(), width * height);
        assert!(occupancy.iter().all(|&o| (-1..=100).contains(&o)));
        let _ = GridGeometry::new(
            width,
            height,
            yaml.resolution,
            [yaml.origin[0], yaml.origin[1]],
        );
    }
});
