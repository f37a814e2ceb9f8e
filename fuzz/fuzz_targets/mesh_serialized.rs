//! Mitsuba serialized meshes: any bytes and shape index give a mesh or an error, never a
//! panic, a hang or an allocation out of proportion to the input.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (index, bytes) = match data.split_first() {
        Some((&i, rest)) => (u32::from(i % 4), rest),
        None => (0, data),
    };
    if let Ok(s) = weld::scene::serialized::parse_serialized(bytes, index) {
        let mesh = s.mesh;
        let n = mesh.positions.len() as u32;
        assert!(mesh.triangles.iter().flatten().all(|&i| i < n));
        assert!(mesh.positions.iter().all(|p| p.is_finite()));
    }
});
