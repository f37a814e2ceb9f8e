//! OBJ front end: any bytes give a mesh or an error, never a panic, a hang or an
//! allocation out of proportion to the input.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = weld::scene::mesh::parse_obj(data) {
        let n = mesh.positions.len() as u32;
        assert!(mesh.triangles.iter().flatten().all(|&i| i < n));
    }
});
