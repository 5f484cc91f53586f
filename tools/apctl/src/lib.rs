//! `apctl`: the ActionPool command line (thesis §6.2.4 "User Interface"). The binary is a thin shell
//! over these modules so tests can drive them directly.

pub mod arm;
pub mod command;
pub mod connect;
pub mod diagram;
pub mod el;
pub mod hal;
pub mod monitor;
pub mod pool;
pub mod record;
pub mod recording;
pub mod service;
pub mod timeline;
pub mod validate;
pub mod world;

/// Text or an attribute value escaped for XML, SVG and X3D (quick-xml's escaper: `&`, `<`, `>`,
/// `"` and `'`).
pub fn xml_text(s: &str) -> std::borrow::Cow<'_, str> {
    quick_xml::escape::escape(s)
}
