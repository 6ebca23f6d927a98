//! A reader of PDS3 labels: ODL (Object Description Language) statements `KEY = VALUE`,
//! `GROUP`/`END_GROUP` and `OBJECT`/`END_OBJECT` blocks, `/* comments */`, quoted strings
//! that run over several lines, bare words, numbers with units in `<…>`, and sequences
//! `( … )` and sets `{ … }` that run over several lines. Reading stops at `END`.
//!
//! No crate on crates.io reads ODL and is kept up (the ones found are unmaintained or read
//! PDS4 XML), so this is a small parser of its own. It keeps the line of every statement
//! and value, so that the errors of whoever reads the label can name them.

use thiserror::Error;

/// A value in a label.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A bare word or number, with its unit when one follows (`0.5 <rad>`).
    Scalar {
        /// The text as written.
        text: String,
        /// The unit, without the brackets.
        unit: Option<String>,
        /// 1-based line.
        line: usize,
    },
    /// A quoted string (line breaks inside it and the indentation after them become one
    /// space).
    Text {
        /// The string.
        text: String,
        /// 1-based line where it starts.
        line: usize,
    },
    /// A sequence `( … )` or set `{ … }`.
    List {
        /// The elements.
        items: Vec<Value>,
        /// 1-based line where it starts.
        line: usize,
    },
}

impl Value {
    /// The line the value starts on.
    pub fn line(&self) -> usize {
        match self {
            Value::Scalar { line, .. } | Value::Text { line, .. } | Value::List { line, .. } => {
                *line
            }
        }
    }

    /// The text of a scalar or string.
    pub fn as_text(&self) -> Option<&str> {
        match self {
            Value::Scalar { text, .. } | Value::Text { text, .. } => Some(text),
            Value::List { .. } => None,
        }
    }
}

/// One statement or block.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// `KEY = VALUE` (a pointer keeps its `^`).
    Attribute {
        /// The key.
        key: String,
        /// The value.
        value: Value,
        /// 1-based line of the key.
        line: usize,
    },
    /// A `GROUP` or `OBJECT` block.
    Block {
        /// `GROUP` or `OBJECT`.
        kind: BlockKind,
        /// Its name.
        name: String,
        /// What it holds.
        items: Vec<Item>,
        /// 1-based line of its start.
        line: usize,
    },
}

/// The two kinds of block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockKind {
    /// `GROUP = NAME … END_GROUP = NAME`.
    Group,
    /// `OBJECT = NAME … END_OBJECT = NAME`.
    Object,
}

/// A label that could not be read.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("line {line}: {message}")]
pub struct OdlError {
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// Deepest nesting of blocks and lists read. Real MER labels nest two or three levels
/// (an `OBJECT` in a `GROUP`, a list of lists); 64 is far beyond any label and keeps the
/// recursive reader's stack to a few kilobytes, whatever a hostile label holds.
pub const MAX_DEPTH: usize = 64;

fn too_deep<T>(line: usize) -> Result<T, OdlError> {
    err(
        line,
        format!("the label nests blocks or lists more than {MAX_DEPTH} levels deep"),
    )
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, OdlError> {
    Err(OdlError {
        line,
        message: message.into(),
    })
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Word(String),
    Text(String),
    Unit(String),
    Equals,
    Open(char),
    Close(char),
    Comma,
}

fn describe(t: &Token) -> String {
    match t {
        Token::Word(w) => format!("{w:?}"),
        Token::Text(s) => format!("the string \"{s}\""),
        Token::Unit(u) => format!("the unit <{u}>"),
        Token::Equals => "'='".into(),
        Token::Open(c) | Token::Close(c) => format!("'{c}'"),
        Token::Comma => "','".into(),
    }
}

struct Lexer<'a> {
    chars: std::iter::Peekable<std::str::Chars<'a>>,
    line: usize,
}

fn is_word_char(c: char) -> bool {
    !(c.is_whitespace() || matches!(c, '=' | '(' | ')' | '{' | '}' | ',' | '"' | '<' | '>'))
}

impl Lexer<'_> {
    /// The next token and its line, skipping white space and comments.
    fn next(&mut self) -> Result<Option<(Token, usize)>, OdlError> {
        loop {
            let Some(&c) = self.chars.peek() else {
                return Ok(None);
            };
            if c == '\n' {
                self.line += 1;
                self.chars.next();
            } else if c.is_whitespace() {
                self.chars.next();
            } else if c == '/' {
                let start = self.line;
                self.chars.next();
                if self.chars.peek() == Some(&'*') {
                    self.chars.next();
                    let mut prev = ' ';
                    loop {
                        match self.chars.next() {
                            None => return err(start, "a comment is not closed with */"),
                            Some('\n') => {
                                self.line += 1;
                                prev = '\n';
                            }
                            Some('/') if prev == '*' => break,
                            Some(ch) => prev = ch,
                        }
                    }
                } else {
                    // A word that starts with '/', such as a path.
                    let mut w = String::from("/");
                    while let Some(&ch) = self.chars.peek() {
                        if !is_word_char(ch) {
                            break;
                        }
                        w.push(ch);
                        self.chars.next();
                    }
                    return Ok(Some((Token::Word(w), start)));
                }
            } else {
                break;
            }
        }
        let line = self.line;
        let Some(c) = self.chars.next() else {
            return Ok(None);
        };
        let token = match c {
            '=' => Token::Equals,
            '(' | '{' => Token::Open(c),
            ')' | '}' => Token::Close(c),
            ',' => Token::Comma,
            '"' => {
                let mut s = String::new();
                loop {
                    match self.chars.next() {
                        None => return err(line, "a quoted string is not closed"),
                        Some('"') => break,
                        Some('\n') => {
                            self.line += 1;
                            // The line break and the next line's indentation are one space.
                            while self.chars.peek().is_some_and(|c| *c == ' ' || *c == '\t') {
                                self.chars.next();
                            }
                            if !s.ends_with(' ') {
                                s.push(' ');
                            }
                        }
                        Some('\r') => {}
                        Some(ch) => s.push(ch),
                    }
                }
                Token::Text(s.trim_end().to_string())
            }
            '<' => {
                let mut s = String::new();
                loop {
                    match self.chars.next() {
                        None | Some('\n') => return err(line, "a unit is not closed with >"),
                        Some('>') => break,
                        Some(ch) => s.push(ch),
                    }
                }
                Token::Unit(s.trim().to_string())
            }
            '>' => return err(line, "a '>' without its '<'"),
            _ => {
                let mut w = String::from(c);
                while let Some(&ch) = self.chars.peek() {
                    if !is_word_char(ch) {
                        break;
                    }
                    w.push(ch);
                    self.chars.next();
                }
                Token::Word(w)
            }
        };
        Ok(Some((token, line)))
    }
}

struct Parser<'a> {
    lexer: Lexer<'a>,
    peeked: Option<(Token, usize)>,
}

impl Parser<'_> {
    fn peek(&mut self) -> Result<Option<&(Token, usize)>, OdlError> {
        if self.peeked.is_none() {
            self.peeked = self.lexer.next()?;
        }
        Ok(self.peeked.as_ref())
    }

    fn take(&mut self) -> Result<Option<(Token, usize)>, OdlError> {
        match self.peeked.take() {
            Some(t) => Ok(Some(t)),
            None => self.lexer.next(),
        }
    }

    /// A value; `depth` counts the lists and blocks it is inside.
    fn value(&mut self, key: &str, key_line: usize, depth: usize) -> Result<Value, OdlError> {
        let Some((token, line)) = self.take()? else {
            return err(
                key_line,
                format!("{key} has no value before the end of the label"),
            );
        };
        match token {
            Token::Word(text) => {
                let unit = match self.peek()? {
                    Some((Token::Unit(_), _)) => match self.take()? {
                        Some((Token::Unit(u), _)) => Some(u),
                        _ => None,
                    },
                    _ => None,
                };
                Ok(Value::Scalar { text, unit, line })
            }
            Token::Text(text) => Ok(Value::Text { text, line }),
            Token::Open(open) => {
                if depth >= MAX_DEPTH {
                    return too_deep(line);
                }
                let close = if open == '(' { ')' } else { '}' };
                let mut items = Vec::new();
                loop {
                    match self.peek()? {
                        None => {
                            return err(
                                line,
                                format!("the list of {key} is not closed with {close}"),
                            );
                        }
                        Some((Token::Close(c), _)) if *c == close && items.is_empty() => {
                            self.take()?;
                            break;
                        }
                        _ => {}
                    }
                    items.push(self.value(key, line, depth + 1)?);
                    match self.take()? {
                        Some((Token::Comma, _)) => {}
                        Some((Token::Close(c), _)) if c == close => break,
                        Some((t, l)) => {
                            return err(
                                line,
                                format!(
                                    "the list of {key} that opens here is not closed: expected ',' or '{close}', found {} on line {l}",
                                    describe(&t)
                                ),
                            );
                        }
                        None => {
                            return err(
                                line,
                                format!("the list of {key} is not closed with {close}"),
                            );
                        }
                    }
                }
                Ok(Value::List { items, line })
            }
            t => err(
                line,
                format!("{key}: expected a value, found {}", describe(&t)),
            ),
        }
    }

    /// Items until `END`, the end of the text, or the `END_GROUP`/`END_OBJECT` of `open`;
    /// `depth` counts the blocks they are inside.
    fn items(
        &mut self,
        open: Option<(BlockKind, &str, usize)>,
        depth: usize,
    ) -> Result<Vec<Item>, OdlError> {
        let mut items = Vec::new();
        loop {
            let Some((token, line)) = self.take()? else {
                if let Some((kind, name, at)) = open {
                    return err(
                        at,
                        format!("{kind:?} {name} has no end before the end of the label"),
                    );
                }
                return Ok(items);
            };
            let key = match token {
                Token::Word(w) => w,
                t => return err(line, format!("expected a keyword, found {}", describe(&t))),
            };
            if key == "END" && !matches!(self.peek()?, Some((Token::Equals, _))) {
                if let Some((kind, name, at)) = open {
                    return err(at, format!("{kind:?} {name} has no end before END"));
                }
                return Ok(items);
            }
            match self.take()? {
                Some((Token::Equals, _)) => {}
                _ => return err(line, format!("{key} is not followed by '='")),
            }
            let value = self.value(&key, line, depth)?;
            match key.as_str() {
                "GROUP" | "OBJECT" | "BEGIN_GROUP" | "BEGIN_OBJECT" => {
                    let kind = if key.ends_with("GROUP") {
                        BlockKind::Group
                    } else {
                        BlockKind::Object
                    };
                    let Some(name) = value.as_text().map(str::to_string) else {
                        return err(line, format!("{key} needs a name"));
                    };
                    if depth >= MAX_DEPTH {
                        return too_deep(line);
                    }
                    let inner = self.items(Some((kind, &name, line)), depth + 1)?;
                    items.push(Item::Block {
                        kind,
                        name,
                        items: inner,
                        line,
                    });
                }
                "END_GROUP" | "END_OBJECT" => {
                    let kind = if key == "END_GROUP" {
                        BlockKind::Group
                    } else {
                        BlockKind::Object
                    };
                    match open {
                        Some((k, name, _)) if k == kind && value.as_text() == Some(name) => {
                            return Ok(items);
                        }
                        _ => {
                            return err(
                                line,
                                format!(
                                    "{key} = {} does not close an open block",
                                    value.as_text().unwrap_or("?")
                                ),
                            );
                        }
                    }
                }
                _ => items.push(Item::Attribute { key, value, line }),
            }
        }
    }
}

/// A parsed label: its top-level items.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    /// The statements and blocks, in order.
    pub items: Vec<Item>,
}

impl Label {
    /// Parse label text (everything after `END` is ignored).
    ///
    /// # Errors
    /// [`OdlError`] naming the line.
    pub fn parse(text: &str) -> Result<Label, OdlError> {
        let mut p = Parser {
            lexer: Lexer {
                chars: text.chars().peekable(),
                line: 1,
            },
            peeked: None,
        };
        let items = p.items(None, 0)?;
        if items.is_empty() {
            return err(1, "the label holds no statements");
        }
        Ok(Label { items })
    }

    /// The top-level attribute `key`.
    pub fn get(&self, key: &str) -> Option<(&Value, usize)> {
        find(&self.items, key)
    }

    /// The first group (or object) named `name`.
    pub fn block(&self, name: &str) -> Option<(&[Item], usize)> {
        self.items.iter().find_map(|i| match i {
            Item::Block {
                name: n,
                items,
                line,
                ..
            } if n == name => Some((items.as_slice(), *line)),
            _ => None,
        })
    }
}

/// The attribute `key` among `items` (not inside nested blocks), with its line.
pub fn find<'a>(items: &'a [Item], key: &str) -> Option<(&'a Value, usize)> {
    items.iter().find_map(|i| match i {
        Item::Attribute {
            key: k,
            value,
            line,
        } if k == key => Some((value, *line)),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statements_groups_lists_units_strings_and_comments() {
        let text = "PDS_VERSION_ID = PDS3\n/* a comment */\nNAME = \"TWO\n     LINES\"\nGROUP = G\n  V = (1 <rad>,-2.5 <rad>,\n       3e-06)\n  S = {A,\"B C\"}\nEND_GROUP = G\nEND\nignored = (\n";
        let l = Label::parse(text).expect("parses");
        assert_eq!(
            l.get("PDS_VERSION_ID").and_then(|(v, _)| v.as_text()),
            Some("PDS3")
        );
        let (name, line) = l.get("NAME").expect("NAME");
        assert_eq!((name.as_text(), line), (Some("TWO LINES"), 3));
        let (g, gline) = l.block("G").expect("group");
        assert_eq!(gline, 5);
        let (v, vline) = find(g, "V").expect("V");
        assert_eq!(vline, 6);
        let Value::List { items, .. } = v else {
            panic!("a list")
        };
        assert_eq!(items.len(), 3);
        assert_eq!(
            items[1],
            Value::Scalar {
                text: "-2.5".into(),
                unit: Some("rad".into()),
                line: 6
            }
        );
        assert_eq!(items[2].line(), 7);
        let (s, _) = find(g, "S").expect("S");
        assert!(matches!(s, Value::List { items, .. } if items.len() == 2));
    }

    #[test]
    fn nesting_is_read_to_the_limit_and_refused_beyond_it() {
        let lists = |n: usize| format!("A = 1\nB = {}1{}\nEND\n", "(".repeat(n), ")".repeat(n));
        assert!(Label::parse(&lists(MAX_DEPTH)).is_ok());
        let e = Label::parse(&lists(MAX_DEPTH + 1)).expect_err("too deep");
        assert_eq!(e.line, 2, "{e}");
        assert!(e.message.contains("64 levels"), "{e}");
        let groups = |n: usize| {
            let mut t = String::from("A = 1\n");
            for i in 0..n {
                t.push_str(&format!("GROUP = G{i}\n"));
            }
            t.push_str("X = 2\n");
            for i in (0..n).rev() {
                t.push_str(&format!("END_GROUP = G{i}\n"));
            }
            t + "END\n"
        };
        assert!(Label::parse(&groups(MAX_DEPTH)).is_ok());
        let e = Label::parse(&groups(MAX_DEPTH + 1)).expect_err("too deep");
        // The block that would be one level too deep opens on line 2 + 64.
        assert_eq!(e.line, 2 + MAX_DEPTH, "{e}");
    }

    proptest::proptest! {
        /// Deep and adversarial nesting (lists, sets and blocks mixed, closed or not, in
        /// any order, up to 3,000 levels): the reader answers without exhausting its stack,
        /// and whatever it accepts nests no deeper than the limit.
        #[test]
        fn hostile_nesting_is_answered_and_never_read_past_the_limit(
            openers in proptest::collection::vec(0u8..4, 0..3000),
            close in proptest::bool::ANY,
            junk in proptest::collection::vec(0u8..5, 0..50),
        ) {
            let mut t = String::from("A = 1\n");
            let mut stack = Vec::new();
            for o in &openers {
                match o {
                    0 => { t.push_str("B = ("); stack.push(")"); }
                    1 => { t.push_str("B = {"); stack.push("}"); }
                    2 => { t.push_str("GROUP = G\n"); stack.push("END_GROUP = G\n"); }
                    _ => { t.push_str("OBJECT = O\n"); stack.push("END_OBJECT = O\n"); }
                }
            }
            t.push('1');
            for j in &junk {
                t.push_str(["(", ")", "{", "}", ",\n"][*j as usize]);
            }
            if close {
                while let Some(c) = stack.pop() {
                    t.push_str(c);
                }
            }
            fn depth(items: &[Item]) -> usize {
                fn value(v: &Value) -> usize {
                    match v {
                        Value::List { items, .. } => 1 + items.iter().map(value).max().unwrap_or(0),
                        _ => 0,
                    }
                }
                items.iter().map(|i| match i {
                    Item::Attribute { value: v, .. } => value(v),
                    Item::Block { items, .. } => 1 + depth(items),
                }).max().unwrap_or(0)
            }
            if let Ok(label) = Label::parse(&t) {
                proptest::prop_assert!(depth(&label.items) <= MAX_DEPTH);
            }
        }
    }

    #[test]
    fn errors_name_the_line() {
        for (text, line) in [
            ("A = 1\nB = (1,2\nC = 3\n", 2),
            ("A = 1\nGROUP = G\nB = 2\n", 2),
            ("A = 1\nEND_GROUP = G\n", 2),
            ("A = \"open\n", 1),
            ("A = 1\n/* never closed\n", 2),
            ("A = 1\nB 2\n", 2),
            ("A = 1\nB = (1 2)\n", 2),
        ] {
            let e = Label::parse(text).expect_err(text);
            assert_eq!(e.line, line, "{text:?}: {e}");
        }
    }
}
