//! Hostile input gets a typed error, never a panic (docs/rules.md, "Bad input and security").

use std::path::Path;

use tasks::Pos;
use tasks::xml::{Limits, XmlReadError, parse, read_file};

fn read(bytes: &[u8]) -> XmlReadError {
    parse(bytes, &Limits::DEFAULT).expect_err("hostile input must be refused")
}

#[test]
fn billion_laughs_is_refused_at_its_dtd() {
    let mut doc =
        String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE lolz [\n <!ENTITY lol \"lol\">\n");
    for i in 1..10 {
        let prev = if i == 1 {
            "lol".to_string()
        } else {
            format!("lol{}", i - 1)
        };
        doc.push_str(&format!(
            " <!ENTITY lol{i} \"{}\">\n",
            format!("&{prev};").repeat(10)
        ));
    }
    doc.push_str("]>\n<Task name=\"&lol9;\"/>\n");
    assert_eq!(
        read(doc.as_bytes()),
        XmlReadError::DtdNotAllowed {
            pos: Pos::new(2, 1)
        }
    );
}

#[test]
fn external_entity_is_refused_at_its_dtd() {
    let doc = "<!DOCTYPE t [<!ENTITY xxe SYSTEM \"file:///etc/passwd\">]>\n<Task name=\"&xxe;\"/>";
    assert!(matches!(
        read(doc.as_bytes()),
        XmlReadError::DtdNotAllowed { .. }
    ));
}

#[test]
fn undefined_entity_in_an_attribute_is_named() {
    let doc = "<Task\n  name=\"&xxe;\"/>";
    assert_eq!(
        read(doc.as_bytes()),
        XmlReadError::UnknownEntity {
            pos: Pos::new(2, 3),
            name: "xxe".into()
        }
    );
}

#[test]
fn undefined_entity_in_text_is_named() {
    assert!(matches!(
        read(b"<Task>&xxe;</Task>"),
        XmlReadError::UnknownEntity { ref name, .. } if name == "xxe"
    ));
}

#[test]
fn hundred_thousand_deep_nesting_stops_at_the_depth_limit() {
    let doc = "<a>".repeat(100_000);
    match read(doc.as_bytes()) {
        XmlReadError::TooDeep { pos, limit } => {
            assert_eq!(limit, Limits::DEFAULT.max_depth);
            // The element one past the limit is reported: 3 characters per `<a>`.
            assert_eq!(pos, Pos::new(1, 1 + 3 * limit as u32));
        }
        other => panic!("wrong error {other:?}"),
    }
}

#[test]
fn huge_attribute_is_refused_by_name() {
    let doc = format!("<Task name=\"t\" description=\"{}\"/>", "x".repeat(1 << 20));
    match read(doc.as_bytes()) {
        XmlReadError::AttributeTooLong { pos, name, len, .. } => {
            assert_eq!(
                (pos, name.as_str(), len),
                (Pos::new(1, 16), "description", 1 << 20)
            );
        }
        other => panic!("wrong error {other:?}"),
    }
}

#[test]
fn file_over_the_size_limit_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("big.xml");
    let file = std::fs::File::create(&path).expect("create");
    // A sparse file: the size check must come from metadata, not from reading it.
    file.set_len(Limits::DEFAULT.max_bytes + 1).expect("grow");
    assert_eq!(
        read_file(&path, &Limits::DEFAULT),
        Err(XmlReadError::TooLarge {
            size: Limits::DEFAULT.max_bytes + 1,
            limit: Limits::DEFAULT.max_bytes
        })
    );
}

#[test]
fn invalid_utf8_is_located() {
    let err = read(b"<Task name=\"ok\">\n  <Target name=\"\xC3\x28\"/>\n</Task>");
    assert_eq!(
        err,
        XmlReadError::InvalidUtf8 {
            pos: Pos::new(2, 17),
            offset: 33
        }
    );
}

#[test]
fn element_count_is_capped() {
    let limits = Limits {
        max_elements: 1000,
        ..Limits::DEFAULT
    };
    let doc = format!("<Task>{}</Task>", "<Target/>".repeat(5000));
    assert!(matches!(
        parse(doc.as_bytes(), &limits),
        Err(XmlReadError::TooManyElements { limit: 1000, .. })
    ));
}

#[test]
fn attribute_count_is_capped() {
    let attrs: String = (0..100).map(|i| format!(" a{i}=\"\"")).collect();
    let doc = format!("<Task{attrs}/>");
    assert!(matches!(
        read(doc.as_bytes()),
        XmlReadError::TooManyAttributes { limit: 64, .. }
    ));
}

#[test]
fn garbage_and_truncated_documents_are_errors_not_panics() {
    let cases: &[&[u8]] = &[
        b"",
        b"   ",
        b"<",
        b"<Task",
        b"<Task name=\"x",
        b"</Task>",
        b"<Task/><Task/>",
        b"text only",
        b"<Task><!-- unterminated",
        b"<Task><![CDATA[x",
        b"<Task a=b/>",
        b"\xFF\xFE<\x00T\x00",
    ];
    for case in cases {
        let result = parse(case, &Limits::DEFAULT);
        assert!(
            result.is_err(),
            "{:?} parsed",
            String::from_utf8_lossy(case)
        );
    }
}

#[test]
fn loader_reports_hostile_files_as_file_line_col() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("deep.xml");
    std::fs::write(&path, "<a>".repeat(100_000)).expect("write");
    let registry = tasks::Registry::new();
    let err = tasks::load(&path, tasks::Library::default(), &registry).expect_err("refused");
    let line = err.to_string();
    assert!(
        line.starts_with(&format!(
            "{}:1:97: elements nested deeper than 32",
            path.display()
        )),
        "{line}"
    );
    assert!(Path::new(&path).exists());
}

/// §5.2 priorities have a range (`tasks::model::PRIORITY_MIN..=PRIORITY_MAX`): one far outside
/// it is refused where it stands, as is one that is not finite; its ends are accepted.
#[test]
fn s5_2_a_priority_outside_its_range_is_refused_at_its_attribute() {
    let dir = tempfile::tempdir().expect("tmp");
    let registry = tasks::Registry::new();
    for (value, ok) in [
        ("1e308", false),
        ("-100.5", false),
        ("inf", false),
        ("100", true),
        ("-100", true),
        ("1.5", true),
    ] {
        let path = dir.path().join("p.xml");
        std::fs::write(
            &path,
            format!("<Action name=\"A\"\n        priority=\"{value}\"/>\n"),
        )
        .expect("write");
        let got = tasks::load(&path, tasks::Library::default(), &registry);
        if ok {
            got.unwrap_or_else(|e| panic!("{value}: {e}"));
            continue;
        }
        let line = got.expect_err(value).to_string();
        assert!(
            line.starts_with(&format!("{}:2:9: ", path.display())) && line.contains("priority"),
            "{value}: {line}"
        );
    }
}

/// §5.7.4: an EL's `error` RESPONSE carries a `severity`, `recoverable` or `serious`; another
/// word, or a severity on a command that raises no error, is refused where it stands.
#[test]
fn s5_7_4_an_error_responses_severity_is_checked_where_it_stands() {
    let dir = tempfile::tempdir().expect("tmp");
    let registry = {
        let mut r = tasks::Registry::new();
        r.register_el_kind(tasks::registry::ElKindSpec {
            name: "timer",
            description: "",
            needs_object: false,
        });
        r
    };
    let path = dir.path().join("e.xml");
    for (response, problem) in [
        (
            r#"<RESPONSE command="error" severity="serious" comment="x"/>"#,
            None,
        ),
        (r#"<RESPONSE command="error"/>"#, None),
        (
            r#"<RESPONSE command="error" severity="grave"/>"#,
            Some("2:29: `severity` must be `recoverable` or `serious`"),
        ),
        (
            r#"<RESPONSE command="rmAction" severity="serious"/>"#,
            Some("2:32: RESPONSE `rmAction` raises no error"),
        ),
    ] {
        std::fs::write(
            &path,
            format!(
                "<ELheader exeFilename=\"timer\" threshold=\"1\">\n  {response}\n</ELheader>\n"
            ),
        )
        .expect("write");
        let got = tasks::load(&path, tasks::Library::default(), &registry);
        match problem {
            None => {
                got.unwrap_or_else(|e| panic!("{response}: {e}"));
            }
            Some(p) => {
                let e = got.expect_err(response).to_string();
                assert!(e.contains(&format!("{}:{p}", path.display())), "{e}");
            }
        }
    }
}
