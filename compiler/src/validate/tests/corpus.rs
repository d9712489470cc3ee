//! The validator behind the whole front end, on the example programs in `rules/`: the brief's
//! acceptance test (Table 1 encoded literally gets the overlap warning with witness facts) and
//! its resolution in the grasping program.

use prodc_ir::FileId;

use super::builder::render;

fn check_file(name: &str) -> crate::Checked {
    let path = format!("{}/../rules/{name}", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    crate::check(FileId(0), &source)
}

#[test]
fn table_1_encoded_literally_overlaps_with_witness_facts() {
    let checked = check_file("table1_literal.rules");
    let overlaps: Vec<_> = checked.diagnostics.iter().filter(|d| d.code == "P0601").collect();
    assert_eq!(overlaps.len(), 1, "{}", render(&checked.diagnostics));
    let d = overlaps[0];
    assert!(d.message.contains("rules move and put_down can fire on the same facts"), "{}", d.message);
    assert_eq!(
        d.notes[0],
        "witness: vision { hand: overlap, object: moving, place: destination } wrist { state: reaction } \
         finger { state: reaction }"
    );
}

#[test]
fn the_grasping_program_tells_move_from_put_down() {
    let checked = check_file("grasp.rules");
    assert!(checked.program.is_some(), "{}", render(&checked.diagnostics));
    assert!(checked.diagnostics.iter().all(|d| d.code != "P0601"), "{}", render(&checked.diagnostics));
}
