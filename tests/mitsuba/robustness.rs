//! Random and mutated input for the parsers, mesh sizes against file sizes, and the
//! spot and environment emitters.

#[allow(unused_imports)]
use super::*;

// ---------------------------------------------------------------- robustness

/// Mutates `base`: byte flips, deletions, insertions of interesting tokens, duplicated
/// slices, truncation.
fn mutate(base: &[u8], rng: &mut Rng, tokens: &[&[u8]]) -> Vec<u8> {
    let mut v = base.to_vec();
    let n = 1 + (rng.next_u32() % 8) as usize;
    for _ in 0..n {
        let len = v.len().max(1);
        let at = rng.next_u32() as usize % len;
        match rng.next_u32() % 6 {
            0 => {
                if !v.is_empty() {
                    let i = at.min(v.len() - 1);
                    v[i] = rng.next_u32() as u8;
                }
            }
            1 => {
                let end = (at + 1 + rng.next_u32() as usize % 16).min(v.len());
                if at < end {
                    v.drain(at..end);
                }
            }
            2 => {
                let t = tokens[rng.next_u32() as usize % tokens.len()];
                let at = at.min(v.len());
                v.splice(at..at, t.iter().copied());
            }
            3 => {
                let end = (at + rng.next_u32() as usize % 64).min(v.len());
                let chunk = v[at.min(end)..end].to_vec();
                let to = rng.next_u32() as usize % (v.len() + 1);
                v.splice(to..to, chunk);
            }
            4 => v.truncate(at),
            _ => {
                if !v.is_empty() {
                    let i = at.min(v.len() - 1);
                    let c = b"0123456789-.e<>/\"= \n"[rng.next_u32() as usize % 20];
                    v[i] = c;
                }
            }
        }
    }
    v
}

/// Mutations that keep the XML well formed more often: a token inserted after a '>', a
/// digit replaced, an element removed.
fn mutate_gently(base: &[u8], rng: &mut Rng, tokens: &[&[u8]]) -> Vec<u8> {
    let mut v = base.to_vec();
    let pick = |v: &[u8], rng: &mut Rng, pred: &dyn Fn(u8) -> bool| -> Option<usize> {
        let idx: Vec<usize> = (0..v.len()).filter(|&i| pred(v[i])).collect();
        (!idx.is_empty()).then(|| idx[rng.next_u32() as usize % idx.len()])
    };
    for _ in 0..1 + rng.next_u32() % 3 {
        match rng.next_u32() % 3 {
            0 => {
                if let Some(i) = pick(&v, rng, &|b| b == b'>') {
                    let t = tokens[rng.next_u32() as usize % tokens.len()];
                    v.splice(i + 1..i + 1, t.iter().copied());
                }
            }
            1 => {
                if let Some(i) = pick(&v, rng, &|b| b.is_ascii_digit()) {
                    v[i] = b"0123456789-.e,"[rng.next_u32() as usize % 14];
                }
            }
            _ => {
                // drop one element: from a '<' to the next '>'
                if let Some(i) = pick(&v, rng, &|b| b == b'<') {
                    if let Some(j) = v[i..].iter().position(|&b| b == b'>') {
                        v.drain(i..i + j + 1);
                    }
                }
            }
        }
    }
    v
}

fn random_bytes(rng: &mut Rng, max: usize) -> Vec<u8> {
    let n = rng.next_u32() as usize % max;
    (0..n).map(|_| rng.next_u32() as u8).collect()
}

#[test]
fn random_and_mutated_input_never_panics() {
    let start = Instant::now();
    let mut rng = Rng::new(77, 1, 2);
    let dir = Path::new(CORNELL).parent().unwrap().join("fuzz.xml");
    let xml = fs::read(CORNELL).unwrap();
    let xml_tokens: &[&[u8]] = &[
        b"<include filename=\"fuzz.xml\"/>",
        b"<ref id=\"x\"/>",
        b"$spp",
        b"<shape type=\"sphere\"><emitter type=\"area\"/></shape>",
        b"<transform name=\"to_world\"><scale value=\"0\"/></transform>",
        b"<bsdf type=\"twosided\" id=\"x\"><ref id=\"x\"/></bsdf>",
        b"<float name=\"fov\" value=\"1e40\"/>",
        b"<integer name=\"width\" value=\"99999999999\"/>",
        b"<spectrum name=\"reflectance\" value=\"700:1, 400:2\"/>",
        b"version=\"0.5\"",
        b"&amp;",
        b"&#0;",
        b"<!--",
        b"]]>",
    ];
    let run = |bytes: &[u8]| -> bool {
        let text = String::from_utf8_lossy(bytes).into_owned();
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| {
            // relative mesh names resolve in tests/data/cornell-scene
            let opts = FileOptions {
                quiet: true,
                lenient: true,
                ..Default::default()
            };
            match mitsuba::load_str(&text, &dir, &opts) {
                Ok(f) => f.camera(cam(8, 8)).is_ok(),
                Err(e) => {
                    // every error names a place
                    let s = e.to_string();
                    assert!(s.contains(".xml:") || s.contains("no light"), "{s}");
                    false
                }
            }
        });
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "slow on input:\n{text}"
        );
        r.unwrap_or_else(|_| panic!("panic on input:\n{text}"))
    };
    let mut loaded = 0;
    for i in 0..4000 {
        let ok = match i % 10 {
            0 => run(&random_bytes(&mut rng, 512)),
            1..=5 => run(&mutate_gently(&xml, &mut rng, xml_tokens)),
            _ => run(&mutate(&xml, &mut rng, xml_tokens)),
        };
        loaded += ok as usize;
    }
    // the mutations reach the element layer: some inputs still load, many do not
    assert!(
        (200..3800).contains(&loaded),
        "{loaded} of 4000 mutated scenes loaded"
    );
    let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\ng g\nf -1 -2 -3\no o\nf 1//1 3//1 4//1\n";
    let ply_ascii = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
    let mut ply_bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        ply_bin.extend_from_slice(&x.to_le_bytes());
    }
    ply_bin.push(3);
    for i in [0u32, 1, 2] {
        ply_bin.extend_from_slice(&i.to_le_bytes());
    }
    let mesh_tokens: &[&[u8]] = &[
        b"f 1/9223372036854775807/1 1 1\n",
        b"f -99 1 1\n",
        b"v 1e39 0 0\n",
        b"element vertex 4294967295\n",
        b"element face 18446744073709551615\n",
        b"property list uint uint vertex_indices\n",
        b"\xff\xff\xff\xff",
        b"nan ",
        b"mtllib x.mtl\nusemtl m\n",
    ];
    for i in 0..20000 {
        let bytes = match i % 4 {
            0 => mutate(obj, &mut rng, mesh_tokens),
            1 => mutate(ply_ascii, &mut rng, mesh_tokens),
            2 => mutate(&ply_bin, &mut rng, mesh_tokens),
            _ => random_bytes(&mut rng, 256),
        };
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| {
            let _ = mesh::parse_obj(&bytes);
            let _ = mesh::parse_ply(&bytes);
        });
        assert!(
            r.is_ok(),
            "panic on mesh input {:?}",
            String::from_utf8_lossy(&bytes)
        );
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "slow on {:?}",
            String::from_utf8_lossy(&bytes)
        );
    }
    assert!(
        start.elapsed() < Duration::from_secs(120),
        "took {:?}",
        start.elapsed()
    );
}

#[test]
fn mesh_sizes_are_checked_against_the_file_size() {
    // a header that claims billions of vertices must fail fast, without allocating them
    let t = Instant::now();
    let e = mesh::parse_ply(b"ply\nformat binary_little_endian 1.0\nelement vertex 3000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n").unwrap_err();
    assert!(e.contains("claims"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(1));
}

#[test]
fn spot_and_envmap_emitters() {
    let dir = TempDir::new("envmap");
    let mut img = weld::image_io::Image::new(4, 3);
    for (i, p) in img.data.iter_mut().enumerate() {
        *p = Rgb::new(i as f32 + 1.0, 0.5, 0.25);
    }
    let map = dir.join("sky.pfm");
    weld::image_io::write_image(&map, &img).unwrap();
    let text = scene(&format!(
        r#"<emitter type="spot"><rgb name="intensity" value="7"/><float name="cutoff_angle" value="40"/>
             <transform name="to_world"><lookat origin="1, 2, 3" target="1, 2, 0" up="0, 1, 0"/></transform></emitter>
           <emitter type="spot"/>
           <emitter type="envmap"><string name="filename" value="{}"/><float name="scale" value="2"/>
             <transform name="to_world"><rotate y="1" angle="90"/></transform></emitter>"#,
        map.display()
    ));
    let s = load(&text);
    assert_eq!(s.lights.len(), 3);
    match &s.lights[0] {
        Light::Spot {
            position,
            frame,
            intensity,
            cos_cutoff,
            cos_falloff_start,
            texture: None,
        } => {
            assert!(close(*position, Vec3::new(1.0, 2.0, 3.0), 1e-6));
            assert!(close(frame.z, -Vec3::Z, 1e-6));
            assert_eq!(*intensity, Rgb::splat(7.0));
            assert!((cos_cutoff - 40f32.to_radians().cos()).abs() < 1e-6);
            assert!((cos_falloff_start - 30f32.to_radians().cos()).abs() < 1e-6);
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[1] {
        // Mitsuba's defaults: at the origin along +z, cutoff 20, beam width 15 degrees
        Light::Spot {
            position,
            frame,
            intensity,
            cos_cutoff,
            cos_falloff_start,
            texture: None,
        } => {
            assert_eq!(*position, Vec3::ZERO);
            assert!(close(frame.z, Vec3::Z, 1e-6));
            assert_eq!(*intensity, Rgb::ONE);
            assert!((cos_cutoff - 20f32.to_radians().cos()).abs() < 1e-6);
            assert!((cos_falloff_start - 15f32.to_radians().cos()).abs() < 1e-6);
        }
        l => panic!("{l:?}"),
    }
    match &s.lights[2] {
        Light::EnvMap(m) => {
            assert_eq!((m.width(), m.height()), (4, 3));
            // bilinear lookup, texel (c, r) at u = (c + 1/2) / 4, v = r / 2: local
            // (sin 2 pi u, 0, -cos 2 pi u) on the horizon is texel (c, 1); the 90 degree
            // rotation about y takes local +x to world -z and local +z to world +x
            let h = std::f32::consts::FRAC_1_SQRT_2;
            let texel = |i: f32| Rgb::new(i + 1.0, 0.5, 0.25) * 2.0;
            assert!(close(m.lookup(Vec3::new(-h, 0.0, -h)), texel(4.0), 1e-4));
            assert!(close(m.lookup(Vec3::new(h, 0.0, -h)), texel(5.0), 1e-4));
            // half way between the two: their mean
            let mid = m.lookup(Vec3::new(0.0, 0.0, -1.0));
            assert!(close(mid, (texel(4.0) + texel(5.0)) * 0.5, 1e-4), "{mid}");
        }
        l => panic!("{l:?}"),
    }
    // a constant and an envmap together are rejected
    let both = scene(&format!(
        r#"<emitter type="envmap"><string name="filename" value="{}"/></emitter>
           <emitter type="constant"/>"#,
        map.display()
    ));
    assert!(load_err(&both, &quiet()).contains("cannot be combined"));
}
