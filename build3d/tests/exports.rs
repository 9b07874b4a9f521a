//! Issue 4, outputs: a real client reads them — the PLY through a PLY parser, the OBJ through an
//! OBJ loader, the PFM back through our reader — and their values agree with the model.

mod common;

use build3d::disparity::disparity_map;
use build3d::export::{obj, pfm, ply, read_pfm};
use build3d::{build, BuildParams, Rig};
use common::{fusion, rectangle};

fn model() -> (build3d::Model, build3d::Camera) {
    let f = fusion(
        96,
        48,
        30,
        &[
            rectangle(1.0, 4, 30, 10, 40, |x, _| 8.0 + 0.1 * x),
            rectangle(2.0, 10, 20, 50, 80, |_, y| 4.0 + 0.5 * y),
            rectangle(3.0, 40, 40, 60, 70, |_, _| 3.0),
        ],
    );
    let camera = Rig::nominal(96).camera(96, 48);
    (build(&f, &camera, &BuildParams::default()), camera)
}

#[test]
fn the_ply_parses_and_holds_the_model() {
    use ply_rs::parser::Parser;
    use ply_rs::ply::{DefaultElement, Property};
    let (model, _) = model();
    assert!(!model.polygons.is_empty() && !model.edges.is_empty());
    let bytes = ply(&model);
    let parsed = Parser::<DefaultElement>::new()
        .read_ply(&mut bytes.as_slice())
        .expect("a valid PLY");
    let vertices = &parsed.payload["vertex"];
    assert_eq!(vertices.len(), model.positions.len());
    for (v, p) in vertices.iter().zip(&model.positions) {
        for (axis, c) in [("x", p.x), ("y", p.y), ("z", p.z)] {
            assert_eq!(v[axis], Property::Float(c as f32));
        }
    }
    // Triangles, each with its steregion and polygon (issue 14: what trimesh and Open3D read).
    let faces = &parsed.payload["face"];
    let triangles: Vec<(usize, &build3d::polygons::Polygon, &[u32; 3])> = model
        .polygons
        .iter()
        .enumerate()
        .flat_map(|(k, p)| p.triangles.iter().map(move |t| (k, p, t)))
        .collect();
    assert_eq!(faces.len(), triangles.len());
    for (face, (k, polygon, t)) in faces.iter().zip(&triangles) {
        let t: Vec<i32> = t.iter().map(|&v| v as i32).collect();
        assert_eq!(face["vertex_indices"], Property::ListInt(t));
        assert_eq!(face["steregion"], Property::Int(polygon.steregion as i32));
        assert_eq!(face["polygon"], Property::Int(*k as i32));
    }
    assert!(!parsed.payload.contains_key("edge"));
}

#[test]
fn the_obj_loads_with_its_polygons() {
    let (model, _) = model();
    let text = obj(&model);
    let options = tobj::LoadOptions {
        triangulate: false,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
        Err(tobj::LoadError::GenericFailure)
    })
    .expect("a valid OBJ");
    // The loader reads the lone rungs (`l`) as faces of two.
    let arities: Vec<u32> = models
        .iter()
        .flat_map(|m| m.mesh.face_arities.clone())
        .collect();
    let faces: Vec<u32> = arities.iter().copied().filter(|&n| n >= 3).collect();
    let rings: Vec<u32> = model.polygons.iter().map(|p| p.ring.len() as u32).collect();
    assert_eq!(faces, rings);
    assert_eq!(arities.len() - faces.len(), model.edges.len());
    assert!(models.iter().any(|m| m.name == "steregion_0"));
}

#[test]
fn the_pfm_round_trips_with_unknown_as_infinity() {
    let (model, camera) = model();
    let map = disparity_map(&model, &camera);
    assert!(map.known() > 0 && map.known() < map.values.len());
    let back = read_pfm(&pfm(&map)).expect("a valid PFM");
    assert_eq!(back, map);
    // The first match's plane: disparity 8 + 0.1 x (rounded at its boundary points).
    let d = map.get(25, 15);
    assert!((d - 10.5).abs() <= 1.0, "{d}");
    assert!(read_pfm(b"Pf\n4 4\n-1\n\0\0").is_err());
    assert!(read_pfm(b"P6\n4 4\n255\n").is_err());
}

#[test]
fn the_cloud_parses_with_a_point_per_known_pixel() {
    use ply_rs::parser::Parser;
    use ply_rs::ply::{DefaultElement, Property};
    let (model, camera) = model();
    let map = disparity_map(&model, &camera);
    let left = protocol::GreyImage {
        width: map.width,
        height: map.height,
        pixels: (0..map.width * map.height)
            .map(|i| (i % 251) as u8)
            .collect(),
    };
    let bytes = build3d::export::cloud(&map, &camera, Some(&left));
    let parsed = Parser::<DefaultElement>::new()
        .read_ply(&mut bytes.as_slice())
        .expect("a valid PLY");
    let points = &parsed.payload["vertex"];
    let known: Vec<usize> = (0..map.values.len())
        .filter(|&i| map.values[i].is_finite())
        .collect();
    assert!(!known.is_empty());
    assert_eq!(points.len(), known.len());
    for (p, &i) in points.iter().zip(&known) {
        let (x, y) = (i as u32 % map.width, i as u32 / map.width);
        let q = camera.robot_point(y as f64, x as f64, map.values[i] as f64);
        assert_eq!(p["z"], Property::Float(q.z as f32));
        assert_eq!(p["red"], Property::UChar(left.pixels[i]));
    }
}
