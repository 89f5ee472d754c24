//! S-expressions as BDDL writes them: atoms and parenthesised lists, `;` comments, each node
//! with its 1-based line.

use crate::error::ImportError;
use std::path::Path;

/// One S-expression node.
#[derive(Debug, Clone, PartialEq)]
pub enum Sexpr {
    /// A bare word or number.
    Atom(String, usize),
    /// A parenthesised list.
    List(Vec<Sexpr>, usize),
}

impl Sexpr {
    /// 1-based line where the node starts.
    pub fn line(&self) -> usize {
        match self {
            Sexpr::Atom(_, l) | Sexpr::List(_, l) => *l,
        }
    }
    /// The atom's text.
    pub fn atom(&self) -> Option<&str> {
        match self {
            Sexpr::Atom(s, _) => Some(s),
            Sexpr::List(..) => None,
        }
    }
    /// The list's items.
    pub fn list(&self) -> Option<&[Sexpr]> {
        match self {
            Sexpr::List(v, _) => Some(v),
            Sexpr::Atom(..) => None,
        }
    }
    /// The first atom of a list (its head, e.g. `:init`).
    pub fn head(&self) -> Option<&str> {
        self.list()?.first()?.atom()
    }
}

/// Parses text holding exactly one top-level list.
pub fn parse(text: &str, path: &Path) -> Result<Sexpr, ImportError> {
    let err = |line: usize, reason: &str| ImportError::Syntax {
        path: path.to_owned(),
        line,
        element: "s-expression".into(),
        reason: reason.into(),
    };
    let mut stack: Vec<(Vec<Sexpr>, usize)> = Vec::new();
    let mut top: Option<Sexpr> = None;
    let mut line = 1;
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match c {
            '\n' => line += 1,
            ';' => {
                while let Some(&(_, c)) = chars.peek() {
                    if c == '\n' {
                        break;
                    }
                    chars.next();
                }
            }
            '(' => {
                if top.is_some() && stack.is_empty() {
                    return Err(err(line, "content after the top-level list"));
                }
                stack.push((Vec::new(), line));
            }
            ')' => {
                let (items, l) = stack.pop().ok_or_else(|| err(line, "unmatched `)`"))?;
                let node = Sexpr::List(items, l);
                match stack.last_mut() {
                    Some((parent, _)) => parent.push(node),
                    None => top = Some(node),
                }
            }
            c if c.is_whitespace() => {}
            _ => {
                let start = i;
                let mut end = i + c.len_utf8();
                while let Some(&(j, c)) = chars.peek() {
                    if c.is_whitespace() || c == '(' || c == ')' || c == ';' {
                        break;
                    }
                    end = j + c.len_utf8();
                    chars.next();
                }
                let atom = Sexpr::Atom(text[start..end].to_owned(), line);
                match stack.last_mut() {
                    Some((parent, _)) => parent.push(atom),
                    None => return Err(err(line, "atom outside any list")),
                }
            }
        }
    }
    if let Some((_, l)) = stack.last() {
        return Err(err(*l, "unclosed `(`"));
    }
    top.ok_or_else(|| err(line, "empty file"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_atoms_and_lines() {
        let s = parse(
            "(define\n (problem X) ; note\n (:goal (And (On a b))))",
            Path::new("x"),
        )
        .unwrap();
        let items = s.list().unwrap();
        assert_eq!(items[0].atom(), Some("define"));
        assert_eq!(items[1].line(), 2);
        assert_eq!(items[2].head(), Some(":goal"));
        assert_eq!(items[2].line(), 3);
    }

    #[test]
    fn malformed_input_is_located() {
        for (t, line) in [
            ("(a\n(b)", 1),
            ("(a))", 1),
            ("(a)\n(b)", 2),
            ("x", 1),
            ("", 1),
        ] {
            match parse(t, Path::new("bad.bddl")) {
                Err(ImportError::Syntax { line: l, .. }) => assert_eq!(l, line, "{t:?}"),
                other => panic!("{t:?}: {other:?}"),
            }
        }
    }
}
