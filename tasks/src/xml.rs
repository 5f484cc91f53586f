//! Bounded XML reading: the first stage of every load.
//!
//! The whole file is checked against [`Limits`] before and while it is tokenised with quick-xml, and
//! turned into a tree of [`Element`]s that remember where each element and attribute starts. Hostile
//! input gets a typed [`XmlReadError`], never a panic: DTDs are refused outright (so entity bombs and
//! external entities never expand), nesting, element count and attribute length are capped, and the
//! text must be UTF-8. The tree is built with an explicit stack, so depth costs no recursion.

use std::path::Path;

use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};

use crate::diag::{LineIndex, Pos, pos_in_bytes};

/// Caps applied to one XML document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest file accepted, checked before anything is read into memory.
    pub max_bytes: u64,
    /// Deepest element nesting (the root is depth 1).
    pub max_depth: usize,
    /// Most elements in one document.
    pub max_elements: usize,
    /// Longest attribute value, in bytes as written in the file.
    pub max_attr_len: usize,
    /// Most attributes on one element.
    pub max_attrs: usize,
}

impl Limits {
    /// Limits for files a person writes: Tasks, Actions and ELs.
    pub const DEFAULT: Limits = Limits {
        max_bytes: 4 * 1024 * 1024,
        max_depth: 32,
        max_elements: 100_000,
        max_attr_len: 64 * 1024,
        max_attrs: 64,
    };
}

impl Default for Limits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Why a document could not be read as XML.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum XmlReadError {
    #[error("cannot read file: {0}")]
    Io(String),
    #[error("file is {size} bytes, larger than the limit of {limit} bytes")]
    TooLarge { size: u64, limit: u64 },
    #[error("invalid UTF-8 at byte {offset}")]
    InvalidUtf8 { pos: Pos, offset: usize },
    #[error("encoding `{encoding}` is not supported; write the file in UTF-8")]
    UnsupportedEncoding { pos: Pos, encoding: String },
    #[error(
        "document type declarations (DTD) are not allowed, so no entities are defined or expanded"
    )]
    DtdNotAllowed { pos: Pos },
    #[error(
        "entity `&{name};` is not defined (only &lt; &gt; &amp; &apos; &quot; and character references are)"
    )]
    UnknownEntity { pos: Pos, name: String },
    #[error("elements nested deeper than {limit} levels")]
    TooDeep { pos: Pos, limit: usize },
    #[error("more than {limit} elements in one document")]
    TooManyElements { pos: Pos, limit: usize },
    #[error("attribute `{name}` is {len} bytes long, longer than the limit of {limit}")]
    AttributeTooLong {
        pos: Pos,
        name: String,
        len: usize,
        limit: usize,
    },
    #[error("more than {limit} attributes on <{element}>")]
    TooManyAttributes {
        pos: Pos,
        element: String,
        limit: usize,
    },
    #[error("<{name}> is never closed{}", found_note(.found))]
    Unclosed {
        pos: Pos,
        name: String,
        found: Option<(String, Pos)>,
    },
    #[error("</{name}> closes no open element")]
    UnexpectedEnd { pos: Pos, name: String },
    #[error("malformed XML: {message}")]
    Syntax { pos: Pos, message: String },
    #[error("the document has no root element")]
    NoRoot,
    #[error("a second root element <{name}>: a document has exactly one")]
    MultipleRoots { pos: Pos, name: String },
}

fn found_note(found: &Option<(String, Pos)>) -> String {
    match found {
        Some((name, pos)) => format!(" (found </{name}> at {pos} instead)"),
        None => " (the file ends first)".to_string(),
    }
}

impl XmlReadError {
    /// Where the problem is; the file start when it concerns the whole file.
    pub fn pos(&self) -> Pos {
        match self {
            Self::Io(_) | Self::TooLarge { .. } | Self::NoRoot => Pos::new(1, 1),
            Self::InvalidUtf8 { pos, .. }
            | Self::UnsupportedEncoding { pos, .. }
            | Self::DtdNotAllowed { pos }
            | Self::UnknownEntity { pos, .. }
            | Self::TooDeep { pos, .. }
            | Self::TooManyElements { pos, .. }
            | Self::AttributeTooLong { pos, .. }
            | Self::TooManyAttributes { pos, .. }
            | Self::Unclosed { pos, .. }
            | Self::UnexpectedEnd { pos, .. }
            | Self::Syntax { pos, .. }
            | Self::MultipleRoots { pos, .. } => *pos,
        }
    }
}

/// One attribute, unescaped and normalised as XML prescribes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attr {
    pub name: String,
    pub value: String,
    pub pos: Pos,
}

/// One element with its attributes and child elements, in document order.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Element {
    pub name: String,
    pub pos: Pos,
    pub attrs: Vec<Attr>,
    pub children: Vec<Element>,
    /// Where the first non-blank text inside this element starts (our formats have none).
    pub text_at: Option<Pos>,
}

/// Reads a file: its size is checked before it is read, then it is parsed with [`parse`].
pub fn read_file(path: &Path, limits: &Limits) -> Result<Element, XmlReadError> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| XmlReadError::Io(e.to_string()))?;
    let size = file
        .metadata()
        .map_err(|e| XmlReadError::Io(e.to_string()))?
        .len();
    if size > limits.max_bytes {
        return Err(XmlReadError::TooLarge {
            size,
            limit: limits.max_bytes,
        });
    }
    // The file may grow between the check and the read: never read more than the limit allows.
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(limits.max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| XmlReadError::Io(e.to_string()))?;
    parse(&bytes, limits)
}

/// Parses one document from bytes.
pub fn parse(bytes: &[u8], limits: &Limits) -> Result<Element, XmlReadError> {
    let len = bytes.len() as u64;
    if len > limits.max_bytes {
        return Err(XmlReadError::TooLarge {
            size: len,
            limit: limits.max_bytes,
        });
    }
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| XmlReadError::InvalidUtf8 {
        pos: pos_in_bytes(bytes, e.valid_up_to()),
        offset: e.valid_up_to(),
    })?;
    TreeBuilder::new(text, *limits).run()
}

struct TreeBuilder<'a> {
    text: &'a str,
    lines: LineIndex,
    limits: Limits,
    stack: Vec<Element>,
    root: Option<Element>,
    elements: usize,
}

impl<'a> TreeBuilder<'a> {
    fn new(text: &'a str, limits: Limits) -> Self {
        Self {
            text,
            lines: LineIndex::new(text),
            limits,
            stack: Vec::new(),
            root: None,
            elements: 0,
        }
    }

    fn pos(&self, offset: u64) -> Pos {
        self.lines
            .pos(self.text, usize::try_from(offset).unwrap_or(usize::MAX))
    }

    fn run(mut self) -> Result<Element, XmlReadError> {
        let mut reader = Reader::from_str(self.text);
        let config = reader.config_mut();
        // We check end names ourselves so the error names the element left open.
        config.check_end_names = false;
        config.trim_text(true);
        loop {
            let before = reader.buffer_position();
            let event = match reader.read_event() {
                Ok(event) => event,
                Err(e) => {
                    return Err(XmlReadError::Syntax {
                        pos: self.pos(reader.error_position()),
                        message: e.to_string(),
                    });
                }
            };
            // Events start after any whitespace the reader trimmed; find the markup start.
            let start = self.text[usize::try_from(before).unwrap_or(0)..]
                .find(|c: char| !c.is_whitespace())
                .map_or(before, |i| before + i as u64);
            match event {
                Event::Start(e) => {
                    let el = self.open(&e, start)?;
                    self.stack.push(el);
                }
                Event::Empty(e) => {
                    let el = self.open(&e, start)?;
                    self.close(el)?;
                }
                Event::End(e) => {
                    let name = e.name().as_ref().to_string();
                    let pos = self.pos(start);
                    match self.stack.pop() {
                        Some(open) if open.name == name => self.close(open)?,
                        Some(open) => {
                            return Err(XmlReadError::Unclosed {
                                pos: open.pos,
                                name: open.name,
                                found: Some((name, pos)),
                            });
                        }
                        None => return Err(XmlReadError::UnexpectedEnd { pos, name }),
                    }
                }
                Event::Text(t) => {
                    if !t.xml10_content().trim().is_empty() {
                        self.note_text(start)?;
                    }
                }
                Event::CData(_) => self.note_text(start)?,
                Event::GeneralRef(r) => {
                    let name = r.xml10_content();
                    if !r.is_char_ref()
                        && quick_xml::escape::resolve_predefined_entity(&name).is_none()
                    {
                        return Err(XmlReadError::UnknownEntity {
                            pos: self.pos(start),
                            name: name.into_owned(),
                        });
                    }
                    self.note_text(start)?;
                }
                Event::DocType(_) => {
                    return Err(XmlReadError::DtdNotAllowed {
                        pos: self.pos(start),
                    });
                }
                Event::Decl(d) => {
                    if let Some(Ok(enc)) = d.encoding() {
                        let enc = enc.into_owned();
                        if !enc.eq_ignore_ascii_case("utf-8") && !enc.eq_ignore_ascii_case("utf8") {
                            return Err(XmlReadError::UnsupportedEncoding {
                                pos: self.pos(start),
                                encoding: enc,
                            });
                        }
                    }
                }
                Event::Comment(_) | Event::PI(_) => {}
                Event::Eof => break,
            }
        }
        if let Some(open) = self.stack.pop() {
            return Err(XmlReadError::Unclosed {
                pos: open.pos,
                name: open.name,
                found: None,
            });
        }
        self.root.ok_or(XmlReadError::NoRoot)
    }

    fn note_text(&mut self, offset: u64) -> Result<(), XmlReadError> {
        let pos = self.pos(offset);
        match self.stack.last_mut() {
            Some(el) => {
                el.text_at.get_or_insert(pos);
                Ok(())
            }
            None => Err(XmlReadError::Syntax {
                pos,
                message: "text outside the root element".into(),
            }),
        }
    }

    fn open(&mut self, e: &BytesStart<'_>, offset: u64) -> Result<Element, XmlReadError> {
        let pos = self.pos(offset);
        if self.stack.len() >= self.limits.max_depth {
            return Err(XmlReadError::TooDeep {
                pos,
                limit: self.limits.max_depth,
            });
        }
        self.elements += 1;
        if self.elements > self.limits.max_elements {
            return Err(XmlReadError::TooManyElements {
                pos,
                limit: self.limits.max_elements,
            });
        }
        let name = e.name().as_ref().to_string();
        let tag_start = usize::try_from(offset).unwrap_or(0);
        let mut attrs = Vec::new();
        for attr in e.attributes().with_checks(true) {
            let attr = attr.map_err(|err| XmlReadError::Syntax {
                pos,
                message: err.to_string(),
            })?;
            let key = attr.key.as_ref().to_string();
            let apos = self.attr_pos(tag_start, &key).unwrap_or(pos);
            if attr.value.len() > self.limits.max_attr_len {
                return Err(XmlReadError::AttributeTooLong {
                    pos: apos,
                    name: key,
                    len: attr.value.len(),
                    limit: self.limits.max_attr_len,
                });
            }
            if attrs.len() >= self.limits.max_attrs {
                return Err(XmlReadError::TooManyAttributes {
                    pos,
                    element: name,
                    limit: self.limits.max_attrs,
                });
            }
            let value = attr
                .normalized_value(XmlVersion::Implicit1_0)
                .map_err(|err| match err {
                    quick_xml::Error::Escape(
                        quick_xml::escape::EscapeError::UnrecognizedEntity(_, name),
                    ) => XmlReadError::UnknownEntity { pos: apos, name },
                    other => XmlReadError::Syntax {
                        pos: apos,
                        message: other.to_string(),
                    },
                })?
                .into_owned();
            attrs.push(Attr {
                name: key,
                value,
                pos: apos,
            });
        }
        Ok(Element {
            name,
            pos,
            attrs,
            children: Vec::new(),
            text_at: None,
        })
    }

    /// Where attribute `key` starts inside the tag that begins at `tag_start`.
    fn attr_pos(&self, tag_start: usize, key: &str) -> Option<Pos> {
        let tag = &self.text[tag_start..];
        let end = tag.find('>').unwrap_or(tag.len());
        let tag = &tag[..end];
        let mut from = 0;
        while let Some(i) = tag[from..].find(key) {
            let at = from + i;
            let before_ok = tag[..at].ends_with(char::is_whitespace);
            let after = tag[at + key.len()..].trim_start();
            if before_ok && after.starts_with('=') {
                return Some(self.lines.pos(self.text, tag_start + at));
            }
            from = at + key.len();
        }
        None
    }

    fn close(&mut self, el: Element) -> Result<(), XmlReadError> {
        match self.stack.last_mut() {
            Some(parent) => parent.children.push(el),
            None if self.root.is_some() => {
                return Err(XmlReadError::MultipleRoots {
                    pos: el.pos,
                    name: el.name,
                });
            }
            None => self.root = Some(el),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(s: &str) -> Result<Element, XmlReadError> {
        parse(s.as_bytes(), &Limits::DEFAULT)
    }

    #[test]
    fn elements_and_attributes_carry_their_positions() {
        let el = read("<a x=\"1\">\n  <b  y='&lt;2&gt;'/>\n</a>").expect("valid");
        assert_eq!(el.pos, Pos::new(1, 1));
        assert_eq!(el.attrs[0].pos, Pos::new(1, 4));
        let b = &el.children[0];
        assert_eq!((b.name.as_str(), b.pos), ("b", Pos::new(2, 3)));
        assert_eq!(b.attrs[0].value, "<2>");
        assert_eq!(b.attrs[0].pos, Pos::new(2, 7));
    }

    #[test]
    fn newlines_in_attribute_values_are_normalised_to_spaces() {
        let el = read("<a c=\"one\ntwo\"/>").expect("valid");
        assert_eq!(el.attrs[0].value, "one two");
    }

    #[test]
    fn unclosed_element_is_reported_where_it_opens() {
        let err = read("<Task>\n  <Target id=\"1\">\n  <Action/>\n</Task>").expect_err("unclosed");
        match err {
            XmlReadError::Unclosed { pos, name, found } => {
                assert_eq!((pos, name.as_str()), (Pos::new(2, 3), "Target"));
                assert_eq!(found, Some(("Task".to_string(), Pos::new(4, 1))));
            }
            other => panic!("wrong error {other:?}"),
        }
    }

    #[test]
    fn unterminated_document_names_the_innermost_open_element() {
        let err = read("<a>\n <b>").expect_err("unterminated");
        assert!(matches!(err, XmlReadError::Unclosed { ref name, found: None, .. } if name == "b"));
    }

    #[test]
    fn second_root_is_rejected() {
        let err = read("<a/><b/>").expect_err("two roots");
        assert!(matches!(err, XmlReadError::MultipleRoots { .. }));
    }

    #[test]
    fn text_inside_elements_is_recorded() {
        let el = read("<a>\n  hi</a>").expect("valid");
        assert_eq!(el.text_at, Some(Pos::new(2, 3)));
    }

    #[test]
    fn duplicate_attributes_are_malformed() {
        let err = read("<a x=\"1\" x=\"2\"/>").expect_err("duplicate");
        assert!(matches!(err, XmlReadError::Syntax { .. }));
    }

    #[test]
    fn non_utf8_declared_encoding_is_refused() {
        let err = read("<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?><a/>").expect_err("latin1");
        assert!(matches!(err, XmlReadError::UnsupportedEncoding { .. }));
    }
}
