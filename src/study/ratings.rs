//! The long format of a study's answers: one row per rating, with the columns
//! `participant,image_set,category,group,rating` and optionally `query` (others are
//! ignored), `group` being `input` or `result` and `rating` a whole number from 1 to 5.
//!
//! Files from other survey tools read too: the separator (comma, semicolon or tab) is
//! detected from the header, a UTF-8 byte-order mark and CRLF line ends are accepted, and
//! [`Columns`] maps another tool's column names to ours.

use super::StudyError;

/// Which image of a set was rated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Group {
    /// The reference image (a photograph or film frame).
    Input,
    /// The render of the automatically lit 3-D scene.
    Result,
}

impl Group {
    /// The name in the long format's `group` column: `input` or `result`.
    pub fn as_str(self) -> &'static str {
        match self {
            Group::Input => "input",
            Group::Result => "result",
        }
    }

    /// Read a `group` cell: `input` or `result`, case and surrounding space ignored.
    pub fn parse(s: &str) -> Option<Group> {
        match s.trim().to_ascii_lowercase().as_str() {
            "input" => Some(Group::Input),
            "result" => Some(Group::Result),
            _ => None,
        }
    }
}

/// One rating of one image on one mood category.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rating {
    /// The participant's id, as the file gives it.
    pub participant: String,
    /// The query (image order) answered; `None` when the file has no `query` column or the
    /// cell is empty. The statistics do not use it.
    pub query: Option<String>,
    /// The image set rated (an input and its result share it).
    pub image_set: String,
    /// The mood category rated.
    pub category: String,
    /// Whether the input or the result was rated.
    pub group: Group,
    /// 1 (does not apply at all) to 5 (applies fully): the paper's five-point Likert scale.
    pub value: u8,
}

/// The columns of the long format, in the order `elum study export` writes them.
pub const COLUMNS: [&str; 6] = [
    "participant",
    "query",
    "image_set",
    "category",
    "group",
    "rating",
];

/// The one column of [`COLUMNS`] a file may leave out.
const OPTIONAL: usize = 1;

/// The separators [`read_long`] tells apart, in the order they are tried.
const SEPARATORS: [(u8, &str); 3] = [(b',', "comma"), (b';', "semicolon"), (b'\t', "tab")];

/// Where each column of the long format is found in a file: under its own name (any case)
/// unless mapped to another tool's name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Columns {
    /// The file's name for each of [`COLUMNS`], in that order.
    names: [String; 6],
    /// Which of them were mapped (errors name both names).
    mapped: [bool; 6],
}

impl Default for Columns {
    fn default() -> Self {
        Columns {
            names: COLUMNS.map(String::from),
            mapped: [false; 6],
        }
    }
}

impl Columns {
    /// Parse `OURS=THEIRS,...` (as `elum study stats --columns`), e.g.
    /// `participant=resp_id,image_set=stimulus`: each of ours named at most once, every
    /// column read from a different one of theirs. An empty text maps nothing.
    pub fn parse(spec: &str) -> Result<Columns, StudyError> {
        let mut columns = Columns::default();
        for item in spec.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let bad = || StudyError::ColumnMapping {
                item: item.to_string(),
            };
            let (ours, theirs) = item.split_once('=').ok_or_else(bad)?;
            let (ours, theirs) = (ours.trim(), theirs.trim());
            if ours.is_empty() || theirs.is_empty() {
                return Err(bad());
            }
            let i = COLUMNS
                .iter()
                .position(|c| c.eq_ignore_ascii_case(ours))
                .ok_or_else(|| StudyError::UnknownColumn {
                    key: ours.to_string(),
                })?;
            if columns.mapped[i] {
                return Err(StudyError::ColumnMappedTwice {
                    key: COLUMNS[i].to_string(),
                });
            }
            columns.names[i] = theirs.to_string();
            columns.mapped[i] = true;
        }
        for (i, a) in columns.names.iter().enumerate() {
            if let Some(j) =
                (i + 1..COLUMNS.len()).find(|&j| a.eq_ignore_ascii_case(&columns.names[j]))
            {
                return Err(StudyError::ColumnShared {
                    first: COLUMNS[i].to_string(),
                    second: COLUMNS[j].to_string(),
                    theirs: a.clone(),
                });
            }
        }
        Ok(columns)
    }

    /// The file's name of our column `ours` (one of [`COLUMNS`]).
    pub fn name(&self, ours: &str) -> Option<&str> {
        COLUMNS
            .iter()
            .position(|c| *c == ours)
            .map(|i| self.names[i].as_str())
    }

    /// Why column `i` is missing from a header read with `separator`.
    fn missing(&self, i: usize, separator: &str, header: &csv::StringRecord) -> String {
        let ours = COLUMNS[i];
        let mut message = if self.mapped[i] {
            format!(
                "no '{}' column (--columns reads {ours} from it)",
                self.names[i]
            )
        } else {
            format!(
                "no '{ours}' column (the long format's columns are participant, image_set, \
                 category, group, rating and optionally query; --columns maps other names to \
                 them)"
            )
        };
        const SHOWN: usize = 8;
        let mut names: Vec<&str> = header.iter().take(SHOWN).collect();
        if header.len() > SHOWN {
            names.push("...");
        }
        message.push_str(&format!(
            "; read as {separator}-separated, the header has: {}",
            names.join(", ")
        ));
        message
    }
}

/// Read the long format from CSV text with our column names. See [`read_long_with`].
pub fn read_long(text: &str) -> Result<Vec<Rating>, StudyError> {
    read_long_with(text, &Columns::default())
}

fn reader(text: &str, separator: u8) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .delimiter(separator)
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes())
}

fn position(header: &csv::StringRecord, name: &str) -> Option<usize> {
    header.iter().position(|h| h.eq_ignore_ascii_case(name))
}

/// Read the long format from CSV text, the columns found by `columns`. The separator is
/// the first of comma, semicolon and tab under which the header holds the participant
/// column (failing that, the one that splits the header into the most fields, for the
/// error); a leading byte-order mark is skipped and CRLF line ends are accepted. Errors
/// name the line (1-based, the header is line 1) and the cause.
pub fn read_long_with(text: &str, columns: &Columns) -> Result<Vec<Rating>, StudyError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut headers = Vec::new();
    for (separator, name) in SEPARATORS {
        let header = reader(text, separator)
            .headers()
            .map_err(|e| csv_error(&e, 1))?
            .clone();
        headers.push((separator, name, header));
    }
    let chosen = headers
        .iter()
        .position(|(_, _, h)| position(h, &columns.names[0]).is_some())
        .unwrap_or_else(|| {
            // None holds it: the one with the most fields, the first of equals, for the error.
            let most = headers.iter().map(|(_, _, h)| h.len()).max().unwrap_or(0);
            headers
                .iter()
                .position(|(_, _, h)| h.len() == most)
                .unwrap_or(0)
        });
    let (separator, separator_name, header) = &headers[chosen];
    let mut index = [None; 6];
    for (i, slot) in index.iter_mut().enumerate() {
        *slot = position(header, &columns.names[i]);
        if slot.is_none() && (i != OPTIONAL || columns.mapped[i]) {
            return Err(StudyError::Ratings {
                line: 1,
                message: columns.missing(i, separator_name, header),
            });
        }
    }
    let mut reader = reader(text, *separator);
    let mut out = Vec::new();
    for (k, record) in reader.records().enumerate() {
        let line = k + 2;
        let record = record.map_err(|e| csv_error(&e, line))?;
        let field = |i: usize| {
            index[i]
                .and_then(|at| record.get(at))
                .unwrap_or("")
                .to_string()
        };
        let bad = |message: String| StudyError::Ratings { line, message };
        let group_text = field(4);
        let group = Group::parse(&group_text).ok_or_else(|| {
            bad(format!(
                "{} '{group_text}' is neither 'input' nor 'result'",
                columns.names[4]
            ))
        })?;
        let rating_text = field(5);
        let value = match rating_text.parse::<u8>() {
            Ok(v @ 1..=5) => v,
            _ => {
                return Err(bad(format!(
                    "{} '{rating_text}' is not a whole number from 1 to 5",
                    columns.names[5]
                )))
            }
        };
        let (participant, image_set, category) = (field(0), field(2), field(3));
        for (i, v) in [(0, &participant), (2, &image_set), (3, &category)] {
            if v.is_empty() {
                return Err(bad(format!("empty {}", columns.names[i])));
            }
        }
        let query = Some(field(1)).filter(|q| !q.is_empty());
        out.push(Rating {
            participant,
            query,
            image_set,
            category,
            group,
            value,
        });
    }
    Ok(out)
}

fn csv_error(e: &csv::Error, line: usize) -> StudyError {
    let line = e
        .position()
        .map(|p| p.line() as usize)
        .filter(|l| *l > 0)
        .unwrap_or(line);
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} fields where the header has {expected_len}"),
        csv::ErrorKind::Utf8 { .. } => "not valid UTF-8 text".to_string(),
        _ => e.to_string(),
    };
    StudyError::Ratings { line, message }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_found_by_name_and_extra_columns_ignored() {
        let text = "rating,extra,group,category,image_set,query,participant\n\
                    4,x,input,Joyful,set1,q2,p9\n 2 ,y, Result ,Sad,set1,q2,p9\n";
        let r = read_long(text).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].participant, "p9");
        assert_eq!(r[0].value, 4);
        assert_eq!(r[1].group, Group::Result);
        assert_eq!(r[1].value, 2);
        assert_eq!(r[1].category, "Sad");
    }

    #[test]
    fn bad_rows_name_their_line() {
        let head = "participant,query,image_set,category,group,rating\n";
        let cases = [
            ("p,q,s,c,input,6\n", 2, "rating '6'"),
            ("p,q,s,c,input,3\np,q,s,c,both,3\n", 3, "group 'both'"),
            ("p,q,s,c,input\n", 2, "5 fields"),
            ("p,q,,c,input,3\n", 2, "empty image_set"),
        ];
        for (body, line, needle) in cases {
            match read_long(&format!("{head}{body}")) {
                Err(StudyError::Ratings { line: l, message }) => {
                    assert_eq!(l, line, "{message}");
                    assert!(message.contains(needle), "{message}");
                }
                other => panic!("{body}: {other:?}"),
            }
        }
        match read_long("participant,query,image_set,category,group\n") {
            Err(StudyError::Ratings { line: 1, message }) => {
                assert!(message.contains("'rating'"), "{message}")
            }
            other => panic!("{other:?}"),
        }
    }

    const OURS: &str = "participant,query,image_set,category,group,rating\n\
                        p1,1,set1,Sad,input,4\np1,1,set1,Sad,result,2\n\
                        p2,2,\"set, two\",Calm,input,5\n";

    #[test]
    fn semicolons_tabs_a_byte_order_mark_and_crlf_read_the_same() {
        let ours = read_long(OURS).unwrap();
        assert_eq!(ours.len(), 3);
        assert_eq!(ours[2].image_set, "set, two");
        for separator in [";", "\t"] {
            let text = OURS
                .replace(',', separator)
                .replace(&format!("\"set{separator} two\""), "\"set, two\"");
            let text = format!("\u{feff}{}", text.replace('\n', "\r\n"));
            assert_eq!(read_long(&text).unwrap(), ours, "{text:?}");
        }
        // The byte-order mark before a comma-separated header, and CRLF.
        let bom = format!("\u{feff}{}", OURS.replace('\n', "\r\n"));
        assert_eq!(read_long(&bom).unwrap(), ours);
    }

    #[test]
    fn query_is_optional() {
        let text = "participant,image_set,category,group,rating\np1,s,Sad,input,4\n";
        let r = read_long(text).unwrap();
        assert_eq!((r[0].query.as_deref(), r[0].value), (None, 4));
        let empty = "participant,query,image_set,category,group,rating\np1,,s,Sad,input,4\n";
        assert_eq!(read_long(empty).unwrap()[0].query, None);
        assert_eq!(read_long(OURS).unwrap()[0].query.as_deref(), Some("1"));
    }

    #[test]
    fn another_tools_names_map_to_ours() {
        let columns =
            Columns::parse("participant=resp_id, image_set=Stimulus,group=condition,rating=score")
                .unwrap();
        assert_eq!(columns.name("participant"), Some("resp_id"));
        assert_eq!(columns.name("category"), Some("category"));
        let text = "resp_id;stimulus;category;condition;score;participant\n\
                    r7;set1;Sad;input;3;ignored\n";
        let r = read_long_with(text, &columns).unwrap();
        assert_eq!(
            (
                r[0].participant.as_str(),
                r[0].image_set.as_str(),
                r[0].value
            ),
            ("r7", "set1", 3)
        );
        // Errors name the file's column.
        let bad = "resp_id;stimulus;category;condition;score\nr7;set1;Sad;both;3\n";
        match read_long_with(bad, &columns) {
            Err(StudyError::Ratings { line: 2, message }) => {
                assert!(message.contains("condition 'both'"), "{message}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_missing_column_names_both_names_and_the_separator() {
        let columns = Columns::parse("participant=resp_id").unwrap();
        match read_long_with(OURS, &columns) {
            Err(StudyError::Ratings { line: 1, message }) => {
                assert!(
                    message.contains("no 'resp_id' column (--columns reads participant from it)"),
                    "{message}"
                );
                assert!(message.contains("comma-separated"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // A mapped query must be there, though our own is optional.
        let columns = Columns::parse("query=list").unwrap();
        assert!(read_long_with(OURS, &columns).is_err());
        // No participant under any separator: the header as the likeliest one splits it.
        match read_long("id;image_set;category;group;rating\nx;s;c;input;3\n") {
            Err(StudyError::Ratings { line: 1, message }) => {
                assert!(message.contains("no 'participant' column"), "{message}");
                assert!(
                    message.contains(
                        "read as semicolon-separated, the header has: id, image_set, category"
                    ),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn bad_mappings_are_refused_naming_the_key() {
        for (spec, needle) in [
            ("participants=id", "'participants' is not a column of the long format (those are participant, query, image_set, category, group, rating)"),
            ("participant", "'participant' is not OURS=THEIRS"),
            ("participant=", "'participant=' is not OURS=THEIRS"),
            ("participant=a,participant=b", "'participant' is mapped twice"),
            ("image_set=category", "'image_set' and 'category' would both be read from the column 'category'"),
        ] {
            match Columns::parse(spec) {
                Err(e) => assert!(e.to_string().contains(needle), "{spec}: {e}"),
                Ok(c) => panic!("{spec}: {c:?}"),
            }
        }
        // Swapping two names is fine.
        assert!(Columns::parse("image_set=category,category=image_set").is_ok());
        assert_eq!(Columns::parse("").unwrap(), Columns::default());
    }
}
