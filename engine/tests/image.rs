//! Network images: a session loaded from its round-tripped image (what `prodc compile` stores)
//! behaves as the one built from the rules, and a malformed image is refused with an error,
//! never a panic. Random programs are checked in `differential.rs`
//! (`image_session_agrees_with_rules_session`).

mod support;

use std::sync::Arc;

use prodc_engine::{NetworkImage, Recorder, Session, Watch};
use prodc_ir::Program;
use serde_json::{Value as Json, json};

/// Manners `n` on a session from rules and one from its image: the same trace, line for line,
/// with everything watched up to `limit` firings, then the same run to the end.
fn manners_twin(n: usize, limit: u64) {
    let (program, mut built) = support::manners::session(n);
    let mut loaded = support::from_round_trip(&Session::new(program.clone()).expect("builds"));
    let text = std::fs::read_to_string(support::manners::data_path(n)).expect("manners data");
    let mut pb = support::manners::program();
    for (t, slots) in prodc_engine::clips_facts::read_facts(&text, &mut pb.program).expect("facts parse") {
        loaded.insert(t, slots).expect("insert");
    }
    assert_eq!(built.agenda(), loaded.agenda());
    built.set_watch(Watch::all());
    loaded.set_watch(Watch::all());
    let (mut a, mut b) = (Recorder::default(), Recorder::default());
    built.run(Some(limit), &mut a).expect("runs");
    loaded.run(Some(limit), &mut b).expect("runs");
    assert_eq!(built.take_trace_text(), loaded.take_trace_text());
    built.set_watch(Watch::default());
    loaded.set_watch(Watch::default());
    let fa = built.run(None, &mut a).expect("runs").fired;
    let fb = loaded.run(None, &mut b).expect("runs").fired;
    assert_eq!(fa, fb);
    assert_eq!(a.0, b.0, "the same seating printed");
    assert_eq!(built.conflict_set(), loaded.conflict_set());
}

#[test]
fn manners_from_image_fires_as_from_rules() {
    manners_twin(16, 50);
    manners_twin(32, 20);
    manners_twin(64, 0);
}

/// Programs of the semantics corpus shapes: every kind of node (joins, `not`, `exists`, NCC
/// groups, tests, `not {}`) appears in the random programs; Manners has sharing and parking.
/// Here: the image and description are what the built session has, after a reset.
#[test]
fn images_describe_the_same_network() {
    let (program, _) = support::manners::session(16);
    let built = Session::new(program).expect("builds");
    let loaded = support::from_round_trip(&built);
    assert_eq!(built.network_description(), loaded.network_description());
    assert_eq!(built.network_size(), loaded.network_size());
}

fn manners_image() -> (Arc<Program>, Json) {
    let (program, _) = support::manners::session(16);
    let image = Session::new(program.clone()).expect("builds").network_image();
    (program, serde_json::to_value(&image).expect("serializes"))
}

fn load_json(program: &Arc<Program>, j: Json) -> Result<Session, String> {
    let image: NetworkImage = serde_json::from_value(j).map_err(|e| e.to_string())?;
    Session::from_image(program.clone(), image).map_err(|e| e.to_string())
}

/// The first node of `kind` (`Join`, `Terminal`, ...) in the image's JSON.
fn first_node<'a>(j: &'a mut Json, kind: &str) -> &'a mut Json {
    j["nodes"]
        .as_array_mut()
        .expect("nodes")
        .iter_mut()
        .find(|n| n["kind"].get(kind).is_some())
        .expect("such a node")
}

#[test]
fn malformed_images_are_errors() {
    let (program, good) = manners_image();
    assert!(load_json(&program, good.clone()).is_ok());
    type Edit = fn(&mut Json);
    let cases: &[(&str, Edit, &str)] = &[
        ("parent out of range", |j| first_node(j, "Join")["parent"] = json!(99_999), "parent"),
        ("parent after the node", |j| j["nodes"][1]["parent"] = json!(5), "parent"),
        (
            "alpha memory out of range",
            |j| first_node(j, "Join")["kind"]["Join"]["alpha"] = json!(99_999),
            "alpha",
        ),
        ("index out of range", |j| first_node(j, "Join")["kind"]["Join"]["right_index"] = json!(7), "index"),
        (
            "variable location",
            |j| {
                let join = &mut first_node(j, "Join")["kind"]["Join"];
                join["locs"] = json!([{ "pos": 40, "slot": null }]);
            },
            "location",
        ),
        (
            "terminal of another rule",
            |j| first_node(j, "Terminal")["kind"]["Terminal"]["rule"] = json!(3),
            "terminal",
        ),
        ("rule out of range", |j| first_node(j, "Terminal")["kind"]["Terminal"]["rule"] = json!(999), "rule"),
        ("template out of range", |j| j["alphas"][0]["template"] = json!(999), "template"),
        (
            "rule count",
            |j| {
                j["rules"].as_array_mut().expect("rules").pop();
            },
            "rules",
        ),
        ("no root", |j| j["nodes"][0] = Json::Null, "root"),
        ("reference count", |j| first_node(j, "Join")["refs"] = json!(9), "users"),
        ("rule's node out of range", |j| j["rules"][0]["nodes"][0] = json!(99_999), "node"),
    ];
    for (what, edit, says) in cases {
        let mut j = good.clone();
        edit(&mut j);
        match load_json(&program, j) {
            Ok(_) => panic!("{what}: loaded"),
            Err(e) => assert!(e.contains(says), "{what}: {e}"),
        }
    }
}

#[test]
fn damaged_bytes_are_errors_not_panics() {
    let (program, _) = support::manners::session(16);
    let bytes = Session::new(program.clone()).expect("builds").network_image().to_bytes();
    for cut in [0, 3, 4, 5, bytes.len() / 3, bytes.len() / 2, bytes.len() - 1] {
        assert!(NetworkImage::from_bytes(&bytes[..cut]).is_err(), "cut at {cut}");
    }
    let mut other = bytes.clone();
    other[0] ^= 1;
    let e = NetworkImage::from_bytes(&other).expect_err("another version");
    assert!(e.contains("version"), "{e}");
    // Flipped bytes decode or not; what decodes loads or is refused, and nothing panics.
    for i in (4..bytes.len()).step_by(7) {
        let mut b = bytes.clone();
        b[i] ^= 0x5a;
        if let Ok(image) = NetworkImage::from_bytes(&b) {
            let _ = Session::from_image(program.clone(), image);
        }
    }
}

/// Every number in the image replaced, one at a time, by a few others: each result is refused
/// or loads and runs Manners 16 (to a limit) without panicking.
#[test]
fn edited_numbers_never_panic() {
    fn numbers(j: &Json, path: &mut Vec<Json>, out: &mut Vec<Vec<Json>>) {
        match j {
            Json::Number(_) => out.push(path.clone()),
            Json::Array(a) => a.iter().enumerate().for_each(|(i, x)| {
                path.push(json!(i));
                numbers(x, path, out);
                path.pop();
            }),
            Json::Object(o) => o.iter().for_each(|(k, x)| {
                path.push(json!(k));
                numbers(x, path, out);
                path.pop();
            }),
            _ => {}
        }
    }
    fn at<'a>(j: &'a mut Json, path: &[Json]) -> &'a mut Json {
        path.iter().fold(j, |j, p| match p {
            Json::String(k) => &mut j[k.as_str()],
            p => &mut j[p.as_u64().expect("index") as usize],
        })
    }
    let (program, good) = manners_image();
    let text = std::fs::read_to_string(support::manners::data_path(16)).expect("manners data");
    let mut pb = support::manners::program();
    let facts = prodc_engine::clips_facts::read_facts(&text, &mut pb.program).expect("facts parse");
    let mut paths = Vec::new();
    numbers(&good, &mut Vec::new(), &mut paths);
    let (mut loaded, mut refused) = (0, 0);
    for path in &paths {
        for v in [0, 1, 2, 7, 70_000] {
            let mut j = good.clone();
            *at(&mut j, path) = json!(v);
            match load_json(&program, j) {
                Ok(mut s) => {
                    loaded += 1;
                    for (t, slots) in facts.iter().take(20) {
                        let _ = s.insert(*t, slots.clone());
                    }
                    let _ = s.run(Some(30), &mut Recorder::default());
                }
                Err(_) => refused += 1,
            }
        }
    }
    assert!(loaded > 0 && refused > 0, "{loaded} loaded, {refused} refused");
}
