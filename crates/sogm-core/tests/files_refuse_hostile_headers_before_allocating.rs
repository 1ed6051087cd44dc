//! Headers are claims: a file whose header asks for more than its bytes can hold is refused
//! by the check on its sizes, before anything is allocated for them (a 2 KB file must not
//! make the reader zero a gigabyte only to find it truncated). The cases were found by
//! fuzzing (`fuzz/`, see the README).
use sogm_core::grid::GridError;
use sogm_core::grid::ros::decode_pgm;

fn format_message(e: GridError) -> String {
    match e {
        GridError::Format { .. } => e.to_string(),
        other => panic!("expected a format error, got {other:?}"),
    }
}

#[test]
fn an_ascii_pgm_asking_for_a_billion_pixels_in_twenty_bytes_is_refused() {
    // The input the map_server fuzz target found: 3 x 344444448 pixels, maxval 2.
    let message = format_message(decode_pgm(b"P2\n3 344444448\n2\n5 0").expect_err("refused"));
    assert!(
        message.contains("need at least 2066666688 bytes"),
        "{message}"
    );
    assert!(message.contains("the file has 20"), "{message}");
}

#[test]
fn ascii_pgms_that_are_complete_still_decode_to_the_last_pixel() {
    // The smallest complete ASCII image: one digit and one separator per pixel.
    assert_eq!(
        decode_pgm(b"P2 2 1 9 0 9").expect("decodes"),
        (2, 1, vec![0, 255])
    );
    let message = format_message(decode_pgm(b"P2 3 1 9 0 9").expect_err("refused"));
    assert!(message.contains("truncated"), "{message}");
}

#[cfg(feature = "npz")]
mod npz {
    use super::format_message;
    use sogm_core::grid::{GridGeometry, SemanticGrid};
    use std::io::{Cursor, Write};

    /// An `.npy` header for a `<f4` array of `shape`, padded as numpy pads it.
    fn npy_header(shape: [usize; 3]) -> Vec<u8> {
        let mut h = format!(
            "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
            shape[0], shape[1], shape[2]
        );
        h.push_str(&" ".repeat((64 - (10 + h.len() + 1) % 64) % 64));
        h.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(h.len() as u16).to_le_bytes());
        out.extend_from_slice(h.as_bytes());
        out
    }

    /// A one-layer 1 x 1 grid file, except that `log_odds.npy` (compressed with `method`)
    /// holds a header for a 16384 x 16384 grid and 8 KiB of zeros, and the archive's
    /// directory claims the full 1 GiB for it.
    fn file_claiming_a_gigabyte(method: zip::CompressionMethod) -> Vec<u8> {
        let honest = SemanticGrid::with_layer_names(
            GridGeometry::new(1, 1, 0.05, [0.0, 0.0]).expect("geometry"),
            &["obstacle"],
        )
        .expect("grid");
        let mut bytes = Cursor::new(Vec::new());
        honest.write_npz(&mut bytes).expect("writes");
        let mut source = zip::ZipArchive::new(Cursor::new(bytes.into_inner())).expect("zip");
        let mut out = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let head = npy_header([16384, 16384, 1]);
        let mut member = head.clone();
        member.extend_from_slice(&[0; 8192]);
        for i in 0..source.len() {
            let file = source.by_index(i).expect("member");
            if file.name().expect("name") != "log_odds.npy" {
                out.raw_copy_file(file).expect("copies");
            }
        }
        let options = zip::write::SimpleFileOptions::default().compression_method(method);
        out.start_file("log_odds.npy", options).expect("starts");
        out.write_all(&member).expect("writes");
        let mut bytes = out.finish().expect("finishes").into_inner();
        // Lie: the member's uncompressed size, in its local header and in the directory.
        let honest_size = (member.len() as u32).to_le_bytes();
        let claimed = ((head.len() + 16384 * 16384 * 4) as u32).to_le_bytes();
        let name = b"log_odds.npy";
        let mut patched = 0;
        for at in 0..bytes.len() - name.len() {
            let size_field = match &bytes[at..at + 4] {
                [0x50, 0x4b, 0x03, 0x04] if bytes[at + 30..].starts_with(name) => at + 22,
                [0x50, 0x4b, 0x01, 0x02] if bytes[at + 46..].starts_with(name) => at + 24,
                _ => continue,
            };
            assert_eq!(bytes[size_field..size_field + 4], honest_size);
            bytes[size_field..size_field + 4].copy_from_slice(&claimed);
            patched += 1;
        }
        assert_eq!(patched, 2, "the local header and the directory entry");
        bytes
    }

    #[test]
    fn a_deflated_member_claiming_a_gigabyte_from_a_few_bytes_is_refused() {
        let bytes = file_claiming_a_gigabyte(zip::CompressionMethod::Deflated);
        assert!(
            bytes.len() < 4096,
            "the whole file has {} bytes",
            bytes.len()
        );
        let message =
            format_message(SemanticGrid::read_npz(Cursor::new(bytes)).expect_err("refused"));
        assert!(
            message.contains("log_odds.npy claims 1073741952 bytes"),
            "{message}"
        );
        assert!(message.contains("corrupt"), "{message}");
    }

    #[test]
    fn a_stored_member_claiming_more_than_the_archive_holds_is_refused() {
        let bytes = file_claiming_a_gigabyte(zip::CompressionMethod::Stored);
        let message =
            format_message(SemanticGrid::read_npz(Cursor::new(bytes)).expect_err("refused"));
        assert!(
            message.contains("log_odds.npy claims 1073741952 bytes"),
            "{message}"
        );
    }

    #[test]
    fn an_honest_file_of_zeros_deflated_to_the_limit_still_reads() {
        // Zeros deflate about 1000 : 1, near deflate's limit: the size check must let
        // every honest file through. A 1000 x 1000 grid, its members deflated at level 9.
        let g = SemanticGrid::with_layer_names(
            GridGeometry::new(1000, 1000, 0.01, [0.0, 0.0]).expect("geometry"),
            &["corner"],
        )
        .expect("grid");
        let mut stored = Cursor::new(Vec::new());
        g.write_npz(&mut stored).expect("writes");
        let mut source = zip::ZipArchive::new(Cursor::new(stored.into_inner())).expect("zip");
        let mut out = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .compression_level(Some(9));
        let mut ratio = 0.0f64;
        for i in 0..source.len() {
            let mut file = source.by_index(i).expect("member");
            let mut data = Vec::new();
            std::io::Read::read_to_end(&mut file, &mut data).expect("reads");
            out.start_file(file.name().expect("name").to_string(), options)
                .expect("starts");
            out.write_all(&data).expect("writes");
        }
        let bytes = out.finish().expect("finishes").into_inner();
        let mut archive = zip::ZipArchive::new(Cursor::new(bytes.clone())).expect("zip");
        for i in 0..archive.len() {
            let file = archive.by_index(i).expect("member");
            ratio = ratio.max(file.size() as f64 / file.compressed_size() as f64);
        }
        assert!(ratio > 500.0, "the log-odds deflate {ratio:.0} : 1");
        assert_eq!(
            SemanticGrid::read_npz(Cursor::new(bytes)).expect("reads"),
            g
        );
    }
}
