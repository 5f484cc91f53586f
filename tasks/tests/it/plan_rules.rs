//! Rules of an aPlan's graph (Table 6.4, appendix B) that the reader checks where they stand.

use tasks::{Library, Registry};

/// A plan of STARTSTATE (0), FINALSTATE (1) and an IF (2) on the variable `again`, joined by
/// `connections` (one per line, from line 10 of the file on).
fn plan(connections: &[&str]) -> String {
    let mut text = String::from(
        r#"<Action name="Loop">
  <Plan>
    <Parameter type="Integer" value="0" name="again"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="FINALSTATE" category="FlowControl" id="1"/>
    <SingleTask name="IF" category="FlowControl" id="2">
      <Parameter type="Integer" value="again" name="IFINPUT"/>
    </SingleTask>
    <Connections>
"#,
    );
    for c in connections {
        text.push_str(&format!("      {c}\n"));
    }
    text.push_str("    </Connections>\n  </Plan>\n</Action>\n");
    text
}

/// The file's first problem without its path, or `Ok` when it loads.
fn load(text: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("Loop.xml");
    std::fs::write(&path, text).expect("write");
    tasks::load(&path, Library::default(), &Registry::new())
        .map(|_| ())
        .map_err(|e| {
            let text = e.to_string().replace(&format!("{}:", path.display()), "");
            text.trim_end().to_string()
        })
}

const START: &str = r#"<Connect From="0" FromPos="3" To="2" ToPos="1"/>"#;
const FALSE_TO_END: &str = r#"<Connect From="2" FromPos="2" To="1" ToPos="1"/>"#;

/// Table 6.4's ToPos names the entry a connection reaches: 1 (top) or 2 (side, as appendix B's
/// loop back). An IF's side is its false exit, so an IF is entered at its top only; an entry
/// that no element has is refused at the connection.
#[test]
fn table_6_4_a_connection_reaches_an_element_at_one_of_its_entries() {
    let back = |to_pos: u32| format!(r#"<Connect From="2" FromPos="3" To="2" ToPos="{to_pos}"/>"#);
    load(&plan(&[START, &back(1), FALSE_TO_END])).expect("a loop into the IF's top");
    let e = load(&plan(&[START, &back(2), FALSE_TO_END])).expect_err("an IF's side is an exit");
    assert_eq!(
        e, "11:7: `IF` (2) has no entry 2 (ToPos; its entries: 1)",
        "{e}"
    );
    let e = load(&plan(&[
        START,
        &back(1),
        r#"<Connect From="2" FromPos="2" To="1" ToPos="0"/>"#,
    ]))
    .expect_err("no element has entry 0");
    assert_eq!(
        e, "12:7: `FINALSTATE` (1) has no entry 0 (ToPos; its entries: 1, 2)",
        "{e}"
    );
    let side = r#"<Connect From="2" FromPos="2" To="1" ToPos="2"/>"#;
    load(&plan(&[START, &back(1), side])).expect("FINALSTATE entered at its side");
}

#[test]
fn table_6_4_nothing_enters_startstate() {
    let into_start = r#"<Connect From="2" FromPos="2" To="0" ToPos="1"/>"#;
    let to_end = r#"<Connect From="2" FromPos="3" To="1" ToPos="1"/>"#;
    let e = load(&plan(&[START, to_end, into_start])).expect_err("a connection into STARTSTATE");
    assert_eq!(
        e, "12:7: a connection enters STARTSTATE, where the plan begins",
        "{e}"
    );
}
