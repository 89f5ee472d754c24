//! A small XML reader for MuJoCo's MJCF: elements, attributes, comments and declarations,
//! each element with its 1-based line. Text content is ignored (MJCF carries none that matters).

use crate::error::ImportError;
use std::path::Path;

/// One XML element.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// Tag name.
    pub name: String,
    /// Attributes in file order.
    pub attrs: Vec<(String, String)>,
    /// Child elements.
    pub children: Vec<Element>,
    /// 1-based line of the opening tag.
    pub line: usize,
}

impl Element {
    /// The value of attribute `key`.
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
    /// Children with tag `name`.
    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> {
        self.children.iter().filter(move |c| c.name == name)
    }
    /// First child with tag `name`.
    pub fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }
}

struct Reader<'a> {
    text: &'a [u8],
    pos: usize,
    line: usize,
    path: &'a Path,
}

impl Reader<'_> {
    fn err(&self, element: &str, reason: impl Into<String>) -> ImportError {
        ImportError::Syntax {
            path: self.path.to_owned(),
            line: self.line,
            element: element.to_owned(),
            reason: reason.into(),
        }
    }
    fn peek(&self) -> Option<u8> {
        self.text.get(self.pos).copied()
    }
    fn bump(&mut self) -> Option<u8> {
        let c = self.peek()?;
        self.pos += 1;
        if c == b'\n' {
            self.line += 1;
        }
        Some(c)
    }
    fn starts_with(&self, s: &str) -> bool {
        self.text[self.pos..].starts_with(s.as_bytes())
    }
    fn skip_ws(&mut self) {
        while matches!(self.peek(), Some(c) if c.is_ascii_whitespace()) {
            self.bump();
        }
    }
    /// Skips until just after `end`; error if the file ends first.
    fn skip_past(&mut self, end: &str, what: &str) -> Result<(), ImportError> {
        while !self.starts_with(end) {
            if self.bump().is_none() {
                return Err(self.err(what, format!("unterminated, expected `{end}`")));
            }
        }
        for _ in 0..end.len() {
            self.bump();
        }
        Ok(())
    }
    fn name(&mut self, what: &str) -> Result<String, ImportError> {
        let start = self.pos;
        while matches!(self.peek(), Some(c) if c.is_ascii_alphanumeric() || b"_-:.".contains(&c)) {
            self.bump();
        }
        if self.pos == start {
            return Err(self.err(what, "expected a name"));
        }
        Ok(String::from_utf8_lossy(&self.text[start..self.pos]).into_owned())
    }
    /// Skips text, comments, declarations and processing instructions up to the next tag.
    fn skip_misc(&mut self) -> Result<(), ImportError> {
        loop {
            while matches!(self.peek(), Some(c) if c != b'<') {
                self.bump();
            }
            if self.starts_with("<!--") {
                self.skip_past("-->", "comment")?;
            } else if self.starts_with("<?") {
                self.skip_past("?>", "declaration")?;
            } else if self.starts_with("<!") {
                self.skip_past(">", "declaration")?;
            } else {
                return Ok(());
            }
        }
    }
    fn element(&mut self) -> Result<Element, ImportError> {
        let line = self.line;
        self.bump(); // '<'
        let name = self.name("tag")?;
        let mut attrs = Vec::new();
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b'/') => {
                    self.bump();
                    if self.bump() != Some(b'>') {
                        return Err(self.err(&format!("<{name}>"), "expected `>` after `/`"));
                    }
                    return Ok(Element {
                        name,
                        attrs,
                        children: Vec::new(),
                        line,
                    });
                }
                Some(b'>') => {
                    self.bump();
                    break;
                }
                Some(_) => {
                    let key = self.name(&format!("<{name}> attribute"))?;
                    self.skip_ws();
                    if self.bump() != Some(b'=') {
                        return Err(self.err(&format!("<{name}> {key}"), "expected `=`"));
                    }
                    self.skip_ws();
                    let quote = self.bump();
                    if !matches!(quote, Some(b'"') | Some(b'\'')) {
                        return Err(self.err(&format!("<{name}> {key}"), "expected a quoted value"));
                    }
                    let start = self.pos;
                    while self.peek() != quote {
                        if self.bump().is_none() {
                            return Err(self.err(&format!("<{name}> {key}"), "unterminated value"));
                        }
                    }
                    let value = String::from_utf8_lossy(&self.text[start..self.pos]).into_owned();
                    self.bump();
                    if attrs.iter().any(|(k, _)| *k == key) {
                        return Err(self.err(&format!("<{name}> {key}"), "duplicate attribute"));
                    }
                    attrs.push((key, value));
                }
                None => return Err(self.err(&format!("<{name}>"), "file ends inside the tag")),
            }
        }
        let mut children = Vec::new();
        loop {
            self.skip_misc()?;
            if self.peek().is_none() {
                return Err(self.err(&format!("<{name}>"), format!("no closing `</{name}>`")));
            }
            if self.starts_with("</") {
                self.bump();
                self.bump();
                let close = self.name("closing tag")?;
                self.skip_ws();
                if self.bump() != Some(b'>') || close != name {
                    return Err(self.err(
                        &format!("</{close}>"),
                        format!("does not close `<{name}>` opened on line {line}"),
                    ));
                }
                return Ok(Element {
                    name,
                    attrs,
                    children,
                    line,
                });
            }
            children.push(self.element()?);
        }
    }
}

/// Parses a whole document and returns its root element.
pub fn parse(text: &str, path: &Path) -> Result<Element, ImportError> {
    let mut r = Reader {
        text: text.as_bytes(),
        pos: 0,
        line: 1,
        path,
    };
    r.skip_misc()?;
    if r.peek().is_none() {
        return Err(r.err("document", "no root element"));
    }
    let root = r.element()?;
    r.skip_misc()?;
    if r.peek().is_some() {
        return Err(r.err("document", "content after the root element"));
    }
    Ok(root)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_nested_elements_with_lines() {
        let t = "<?xml version='1.0'?>\n<mujoco model=\"m\">\n <!-- c -->\n <body pos=\"0 0\n 1\"><geom type='box'/></body>\n</mujoco>";
        let root = parse(t, Path::new("t.xml")).unwrap();
        assert_eq!(root.name, "mujoco");
        let body = root.child("body").unwrap();
        assert_eq!(body.line, 4);
        assert_eq!(body.attr("pos"), Some("0 0\n 1"));
        assert_eq!(body.children[0].attr("type"), Some("box"));
    }

    #[test]
    fn malformed_documents_give_located_errors() {
        for (t, line) in [
            ("<a>\n<b>\n</a>", 3),
            ("<a x=1/>", 1),
            ("<a>\n\n<b x=\"1\" x=\"2\"/></a>", 3),
            ("", 1),
            ("<a><!-- never closed", 1),
            ("<a/><b/>", 1),
        ] {
            match parse(t, Path::new("bad.xml")) {
                Err(ImportError::Syntax { line: l, path, .. }) => {
                    assert_eq!(path, Path::new("bad.xml"));
                    assert_eq!(l, line, "{t:?}");
                }
                other => panic!("{t:?}: {other:?}"),
            }
        }
    }
}
