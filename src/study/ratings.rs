//! The long format of a study's answers: one row per rating, with the columns
//! `participant,query,image_set,category,group,rating` (others are ignored), `group` being
//! `input` or `result` and `rating` a whole number from 1 to 5.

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
    pub fn as_str(self) -> &'static str {
        match self {
            Group::Input => "input",
            Group::Result => "result",
        }
    }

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
    pub participant: String,
    pub query: String,
    pub image_set: String,
    pub category: String,
    pub group: Group,
    /// 1 (does not apply at all) to 5 (applies fully): the paper's five-point Likert scale.
    pub value: u8,
}

/// The columns the long format must have.
pub const COLUMNS: [&str; 6] = [
    "participant",
    "query",
    "image_set",
    "category",
    "group",
    "rating",
];

/// Read the long format from CSV text. Errors name the line (1-based, the header is line
/// 1) and the cause.
pub fn read_long(text: &str) -> Result<Vec<Rating>, StudyError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| csv_error(&e, 1))?.clone();
    let mut index = [0usize; 6];
    for (slot, name) in index.iter_mut().zip(COLUMNS) {
        *slot = headers
            .iter()
            .position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(name))
            .ok_or_else(|| StudyError::Ratings {
                line: 1,
                message: format!(
                    "no '{name}' column (the long format has {})",
                    COLUMNS.join(",")
                ),
            })?;
    }
    let mut out = Vec::new();
    for (k, record) in reader.records().enumerate() {
        let line = k + 2;
        let record = record.map_err(|e| csv_error(&e, line))?;
        let field = |i: usize| record.get(index[i]).unwrap_or("").to_string();
        let bad = |message: String| StudyError::Ratings { line, message };
        let group_text = field(4);
        let group = Group::parse(&group_text).ok_or_else(|| {
            bad(format!(
                "group '{group_text}' is neither 'input' nor 'result'"
            ))
        })?;
        let rating_text = field(5);
        let value = match rating_text.parse::<u8>() {
            Ok(v @ 1..=5) => v,
            _ => {
                return Err(bad(format!(
                    "rating '{rating_text}' is not a whole number from 1 to 5"
                )))
            }
        };
        let (participant, image_set, category) = (field(0), field(2), field(3));
        for (name, v) in [
            ("participant", &participant),
            ("image_set", &image_set),
            ("category", &category),
        ] {
            if v.is_empty() {
                return Err(bad(format!("empty {name}")));
            }
        }
        out.push(Rating {
            participant,
            query: field(1),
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
}
