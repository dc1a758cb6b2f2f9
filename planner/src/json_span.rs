//! Where a value sits in JSON text, for the errors of the crate's file formats (scenario and
//! knowledge files): field paths printed like `objects[2].pose`, 1-based line and character
//! column of a byte offset or of serde_json's position, a small scanner that finds the value at
//! a path, and the `FILE:LINE:COLUMN: FIELD: message` form every such error prints.
//!
//! serde keeps no spans, so errors found after parsing are placed by scanning the (by then
//! known valid) JSON text for the offending value, or its nearest enclosing value present in
//! the file. Columns count characters, not bytes. Nothing here panics on any input.

use std::fmt;
use std::path::Path;

/// `FILE:LINE:COLUMN: FIELD: message`, as every file format of the crate reports errors; the
/// position is left out when the file could not be read (line 0), the field when the error
/// concerns the whole document.
pub(crate) fn write_positioned(
    f: &mut fmt::Formatter<'_>,
    file: &Path,
    line: usize,
    column: usize,
    field: &str,
    message: &dyn fmt::Display,
) -> fmt::Result {
    write!(f, "{}:", file.display())?;
    if line > 0 {
        write!(f, "{line}:{column}:")?;
    }
    if !field.is_empty() {
        write!(f, " {field}:")?;
    }
    write!(f, " {message}")
}

/// One step of a field path: a key of a JSON object or an index into a JSON array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum PathSegment {
    /// A member of an object.
    Key(String),
    /// An element of an array.
    Index(usize),
}

/// A JSON path from the document root, printed like `objects[2].pose`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct FieldPath(Vec<PathSegment>);

impl FieldPath {
    /// The path one member `key` deeper.
    pub(crate) fn key(&self, key: &str) -> Self {
        let mut segments = self.0.clone();
        segments.push(PathSegment::Key(key.to_owned()));
        Self(segments)
    }

    /// The path one element `index` deeper.
    pub(crate) fn index(&self, index: usize) -> Self {
        let mut segments = self.0.clone();
        segments.push(PathSegment::Index(index));
        Self(segments)
    }

    /// The path serde_path_to_error tracked, up to the first segment it could not name.
    pub(crate) fn from_serde(path: &serde_path_to_error::Path) -> Self {
        let segments = path
            .iter()
            .map_while(|segment| match segment {
                serde_path_to_error::Segment::Seq { index } => Some(PathSegment::Index(*index)),
                serde_path_to_error::Segment::Map { key } => Some(PathSegment::Key(key.clone())),
                // An externally tagged variant is a key in JSON.
                serde_path_to_error::Segment::Enum { variant } => Some(PathSegment::Key(variant.clone())),
                serde_path_to_error::Segment::Unknown => None,
            })
            .collect();
        Self(segments)
    }

    /// The steps from the document root.
    pub(crate) fn segments(&self) -> &[PathSegment] {
        &self.0
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, segment) in self.0.iter().enumerate() {
            match segment {
                PathSegment::Key(key) if i == 0 => write!(f, "{key}")?,
                PathSegment::Key(key) => write!(f, ".{key}")?,
                PathSegment::Index(index) => write!(f, "[{index}]")?,
            }
        }
        Ok(())
    }
}

/// The printed form (`actions[0].label`) of a path serde_path_to_error tracked; shared with the
/// knowledge loader so both formats name fields alike.
pub(crate) fn serde_field(path: &serde_path_to_error::Path) -> String {
    FieldPath::from_serde(path).to_string()
}

/// serde_json's (line, byte column) as a 1-based (line, character column), as every error of
/// the crate's file formats reports it.
pub(crate) fn serde_position(text: &str, line: usize, column: usize) -> (usize, usize) {
    position_of_offset(text, offset_of_serde_position(text, line, column))
}

/// 1-based line and column (in characters) of the byte `offset` of `text`.
pub(crate) fn position_of_offset(text: &str, offset: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..offset.min(text.len())];
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    // Count characters by their first byte, so an offset inside a character still counts it.
    let column = 1 + before[line_start..]
        .iter()
        .filter(|&&b| (b & 0xC0) != 0x80)
        .count();
    (line, column)
}

/// Byte offset of the byte serde_json points at: it reports the 1-based line and the 1-based
/// byte column of the last byte it read (column 0 when it read none on that line).
pub(crate) fn offset_of_serde_position(text: &str, line: usize, column: usize) -> usize {
    let line_start = if line <= 1 {
        0
    } else {
        text.match_indices('\n')
            .nth(line - 2)
            .map_or(text.len(), |(i, _)| i + 1)
    };
    (line_start + column.saturating_sub(1)).min(text.len())
}

/// Position of the value at `path` in the JSON `text`, or `None` when the path is absent or the
/// text is not shaped as the path expects. Meant for text that already parsed; it never panics.
fn locate(text: &str, path: &[PathSegment]) -> Option<(usize, usize)> {
    let mut scanner = Scanner {
        bytes: text.as_bytes(),
        offset: 0,
    };
    scanner.skip_whitespace();
    scanner.peek()?;
    for segment in path {
        match segment {
            PathSegment::Key(key) => scanner.enter_member(key)?,
            PathSegment::Index(index) => scanner.enter_element(*index)?,
        }
    }
    Some(position_of_offset(text, scanner.offset))
}

/// Position of the value at a printed path such as `actions[0].subsystems[1]` (the form
/// serde_path_to_error prints), or of its nearest present ancestor. Other file formats of the
/// crate (knowledge files) use it for their validation errors.
pub(crate) fn locate_field(text: &str, field: &str) -> Option<(usize, usize)> {
    let mut path = Vec::new();
    for part in field.split('.').filter(|p| !p.is_empty()) {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            path.push(PathSegment::Key(key.to_owned()));
        }
        while let Some(close) = rest.find(']') {
            path.push(PathSegment::Index(rest[1..close].parse().ok()?));
            rest = &rest[close + 1..];
        }
    }
    Some(locate_nearest(text, &path))
}

/// Position of the value at `path`, or of its nearest ancestor that is present; (1, 1) when
/// not even the root is.
pub(crate) fn locate_nearest(text: &str, path: &[PathSegment]) -> (usize, usize) {
    (0..=path.len())
        .rev()
        .find_map(|length| locate(text, &path[..length]))
        .unwrap_or((1, 1))
}

/// A cursor over JSON text that steps into members and elements and skips whole values.
struct Scanner<'a> {
    bytes: &'a [u8],
    offset: usize,
}

impl Scanner<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.offset).copied()
    }

    fn skip_whitespace(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.offset += 1;
        }
    }

    /// Consumes `byte` (after whitespace) or fails.
    fn expect(&mut self, byte: u8) -> Option<()> {
        self.skip_whitespace();
        (self.peek()? == byte).then(|| self.offset += 1)
    }

    /// With the cursor on an object, moves it to the value of member `key`.
    fn enter_member(&mut self, key: &str) -> Option<()> {
        self.expect(b'{')?;
        self.skip_whitespace();
        if self.peek()? == b'}' {
            return None;
        }
        loop {
            self.skip_whitespace();
            let name = self.read_string()?;
            self.expect(b':')?;
            self.skip_whitespace();
            if name == key {
                return Some(());
            }
            self.skip_value()?;
            self.skip_whitespace();
            match self.peek()? {
                b',' => self.offset += 1,
                _ => return None,
            }
        }
    }

    /// With the cursor on an array, moves it to element `index`.
    fn enter_element(&mut self, index: usize) -> Option<()> {
        self.expect(b'[')?;
        self.skip_whitespace();
        if self.peek()? == b']' {
            return None;
        }
        for _ in 0..index {
            self.skip_value()?;
            self.expect(b',')?;
        }
        self.skip_whitespace();
        Some(())
    }

    /// Skips the value under the cursor: a string, an object or array with everything nested in
    /// it, or a number or literal.
    fn skip_value(&mut self) -> Option<()> {
        self.skip_whitespace();
        match self.peek()? {
            b'"' => self.skip_string(),
            b'{' | b'[' => {
                let mut depth = 0usize;
                loop {
                    match self.peek()? {
                        b'"' => self.skip_string()?,
                        b'{' | b'[' => {
                            depth += 1;
                            self.offset += 1;
                        }
                        b'}' | b']' => {
                            depth -= 1;
                            self.offset += 1;
                            if depth == 0 {
                                return Some(());
                            }
                        }
                        _ => self.offset += 1,
                    }
                }
            }
            _ => {
                let start = self.offset;
                while self
                    .peek()
                    .is_some_and(|b| !matches!(b, b',' | b'}' | b']' | b' ' | b'\t' | b'\n' | b'\r'))
                {
                    self.offset += 1;
                }
                (self.offset > start).then_some(())
            }
        }
    }

    /// Skips a string, cursor on its opening quote. Bytes of multi-byte characters never equal
    /// `"` or `\`, so a byte scan is exact.
    fn skip_string(&mut self) -> Option<()> {
        self.expect(b'"')?;
        loop {
            match self.peek()? {
                b'\\' => self.offset += 2,
                b'"' => {
                    self.offset += 1;
                    return Some(());
                }
                _ => self.offset += 1,
            }
        }
    }

    /// Reads and unescapes a string, cursor on its opening quote.
    fn read_string(&mut self) -> Option<String> {
        let start = self.offset + 1;
        self.skip_string()?;
        let raw = std::str::from_utf8(self.bytes.get(start..self.offset - 1)?).ok()?;
        if !raw.contains('\\') {
            return Some(raw.to_owned());
        }
        let mut decoded = String::with_capacity(raw.len());
        let mut chars = raw.chars();
        let mut utf16 = Vec::new();
        while let Some(c) = chars.next() {
            if c != '\\' {
                decoded.push(c);
                continue;
            }
            let escaped = chars.next()?;
            if escaped != 'u' {
                utf16.clear();
            }
            match escaped {
                '"' => decoded.push('"'),
                '\\' => decoded.push('\\'),
                '/' => decoded.push('/'),
                'b' => decoded.push('\u{8}'),
                'f' => decoded.push('\u{c}'),
                'n' => decoded.push('\n'),
                'r' => decoded.push('\r'),
                't' => decoded.push('\t'),
                'u' => {
                    let hex: String = chars.by_ref().take(4).collect();
                    let unit = u16::from_str_radix(&hex, 16).ok()?;
                    utf16.push(unit);
                    // A high surrogate waits for its low half.
                    if !(0xD800..0xDC00).contains(&unit) {
                        decoded.extend(
                            char::decode_utf16(utf16.drain(..))
                                .map(|c| c.unwrap_or(char::REPLACEMENT_CHARACTER)),
                        );
                    }
                }
                _ => return None,
            }
        }
        Some(decoded)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(key: &str) -> PathSegment {
        PathSegment::Key(key.to_owned())
    }

    fn index(index: usize) -> PathSegment {
        PathSegment::Index(index)
    }

    #[test]
    fn locate_finds_values_through_nesting_works() {
        let text = "{\n  \"a\": [1, [2, 3], {\"b\": [4, 5]}],\n  \"c\": true\n}";
        assert_eq!(locate(text, &[]), Some((1, 1)));
        assert_eq!(locate(text, &[key("a")]), Some((2, 8)));
        assert_eq!(locate(text, &[key("a"), index(0)]), Some((2, 9)));
        assert_eq!(locate(text, &[key("a"), index(1), index(1)]), Some((2, 16)));
        assert_eq!(
            locate(text, &[key("a"), index(2), key("b"), index(1)]),
            Some((2, 30))
        );
        assert_eq!(locate(text, &[key("c")]), Some((3, 8)));
    }

    #[test]
    fn locate_skips_strings_with_escapes_and_brackets_works() {
        let text = r#"{"s": "a \"}] [{\\", "t\"": 1, "u": "x", "n\u0061me": 2}"#;
        assert_eq!(locate(text, &[key("t\"")]), Some((1, 29)));
        assert_eq!(locate(text, &[key("u")]), Some((1, 37)));
        // Keys compare after unescaping, as serde sees them.
        assert_eq!(locate(text, &[key("name")]), Some((1, 55)));
    }

    #[test]
    fn locate_counts_columns_in_characters_works() {
        let text = "{\"é\": \"😀\", \"b\": 1}";
        assert_eq!(locate(text, &[key("b")]), Some((1, 17)));
        let text = "{\"\\ud83d\\ude00\": 7}";
        assert_eq!(locate(text, &[key("😀")]), Some((1, 18)));
    }

    #[test]
    fn locate_tolerates_whitespace_everywhere_works() {
        let text = " \r\n\t{ \"a\"\n :\n\t[ 1 ,\r\n 2 ] } ";
        assert_eq!(locate(text, &[]), Some((2, 2)));
        assert_eq!(locate(text, &[key("a"), index(1)]), Some((5, 2)));
    }

    #[test]
    fn locate_absent_paths_are_none_works() {
        let text = r#"{"a": [1, 2], "b": {}, "c": []}"#;
        assert_eq!(locate(text, &[key("x")]), None);
        assert_eq!(locate(text, &[key("a"), index(2)]), None);
        assert_eq!(locate(text, &[key("a"), key("x")]), None);
        assert_eq!(locate(text, &[key("b"), key("x")]), None);
        assert_eq!(locate(text, &[key("c"), index(0)]), None);
        assert_eq!(locate(text, &[key("a"), index(0), index(0)]), None);
        assert_eq!(locate("", &[]), None);
        assert_eq!(locate("{\"a\": [1, ", &[key("a"), index(5)]), None);
    }

    #[test]
    fn locate_nearest_falls_back_to_parent_works() {
        let text = "{\n  \"task\": { \"goal\": [1, 2] }\n}";
        assert_eq!(
            locate_nearest(text, &[key("task"), key("approach"), key("people")]),
            (2, 11)
        );
        assert_eq!(locate_nearest(text, &[key("robot")]), (1, 1));
        assert_eq!(locate_nearest("", &[key("robot")]), (1, 1));
    }

    /// Byte offset of a 1-based (line, character column) position.
    fn offset_of_position(text: &str, (line, column): (usize, usize)) -> usize {
        let line_start: usize = text.split_inclusive('\n').take(line - 1).map(str::len).sum();
        let within: usize = text[line_start..]
            .chars()
            .take(column - 1)
            .map(char::len_utf8)
            .sum();
        line_start + within
    }

    /// Every path into `value`, with the value found there.
    fn all_paths(
        value: &serde_json::Value,
        prefix: &mut Vec<PathSegment>,
        out: &mut Vec<(Vec<PathSegment>, serde_json::Value)>,
    ) {
        out.push((prefix.clone(), value.clone()));
        match value {
            serde_json::Value::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    prefix.push(PathSegment::Index(i));
                    all_paths(item, prefix, out);
                    prefix.pop();
                }
            }
            serde_json::Value::Object(members) => {
                for (name, member) in members {
                    prefix.push(PathSegment::Key(name.clone()));
                    all_paths(member, prefix, out);
                    prefix.pop();
                }
            }
            _ => {}
        }
    }

    /// Arbitrary JSON whose strings are full of quotes, escapes, brackets and multi-byte
    /// characters.
    fn json_value() -> impl proptest::strategy::Strategy<Value = serde_json::Value> {
        use proptest::prelude::*;
        let text = "[a-c\"\\\\/\n\t\u{e9}\u{1F600}{}\\[\\],: ]{0,6}";
        let leaf = prop_oneof![
            Just(serde_json::Value::Null),
            any::<bool>().prop_map(serde_json::Value::Bool),
            (-1.0e6..1.0e6f64).prop_map(|x| serde_json::json!(x)),
            any::<i32>().prop_map(|x| serde_json::json!(x)),
            text.prop_map(serde_json::Value::String),
        ];
        leaf.prop_recursive(4, 48, 6, move |inner| {
            prop_oneof![
                proptest::collection::vec(inner.clone(), 0..6).prop_map(serde_json::Value::Array),
                proptest::collection::btree_map(text, inner, 0..6)
                    .prop_map(|members| serde_json::Value::Object(members.into_iter().collect())),
            ]
        })
    }

    proptest::proptest! {
        #[test]
        fn locate_points_at_the_value_at_every_path_works(value in json_value(), pretty in proptest::bool::ANY) {
            let text = if pretty {
                serde_json::to_string_pretty(&value).unwrap()
            } else {
                serde_json::to_string(&value).unwrap()
            };
            // Compare with the text read back: serde_json's float printing does not round-trip.
            let value: serde_json::Value = serde_json::from_str(&text).unwrap();
            let mut paths = Vec::new();
            all_paths(&value, &mut Vec::new(), &mut paths);
            for (path, expected) in paths {
                let position = locate(&text, &path);
                proptest::prop_assert!(position.is_some(), "{:?} not found in {}", path, text);
                let offset = offset_of_position(&text, position.unwrap());
                let found = serde_json::Deserializer::from_str(&text[offset..])
                    .into_iter::<serde_json::Value>()
                    .next()
                    .map(Result::unwrap);
                proptest::prop_assert_eq!(found, Some(expected));
            }
        }
    }

    #[test]
    fn field_path_prints_like_json_path_works() {
        let path = FieldPath::default().key("objects").index(2).key("pose").index(0);
        assert_eq!(path.to_string(), "objects[2].pose[0]");
        assert_eq!(FieldPath::default().to_string(), "");
    }
}
