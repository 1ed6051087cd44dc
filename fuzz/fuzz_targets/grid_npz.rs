//! `.npz` grid files: any bytes are refused with an error or read into a grid that writes
//! back and reads again to the same grid. Never a panic, never an allocation the file's
//! bytes do not justify.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::grid::SemanticGrid;
use std::io::Cursor;

fuzz_target!(|data: &[u8]| {
    if let Ok(grid) = SemanticGrid::read_npz(Cursor::new(data)) {
        let mut out = Cursor::new(Vec::new());
        grid.write_npz(&mut out)
            .expect("a grid that was read writes back");
        let again = SemanticGrid::read_npz(Cursor::new(out.into_inner())).expect("reads back");
        assert_eq!(again, grid);
    }
});
