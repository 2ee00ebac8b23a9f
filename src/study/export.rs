//! A study's answers as CSV.
//!
//! - [`Format::Long`]: one row per rating of a set's image, with exactly the columns
//!   `participant,query,image_set,category,group,rating` ([`super::ratings::COLUMNS`]), as
//!   `elum study stats` reads them. `query` is 1-based; `group` is `input` or `result`.
//!   Fillers belong to no set, so they have no row here (the wide format has them).
//! - [`Format::Wide`]: one row per participant: `participant,query,completed`, then one
//!   column per set, group and category (`SET/input/CATEGORY`, `SET/result/CATEGORY`) and
//!   per filler and category (`filler/IMAGE/CATEGORY`); an unanswered rating is empty.
//!
//! Participants come in the order of their random ids (which says nothing about when they
//! took part), and only those who finished unless partial answers are asked for.

use super::design::{Role, Study};
use super::store::Record;
use super::StudyError;

/// The export's layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// One row per rating (`csv`).
    Long,
    /// One row per participant (`csv-wide`).
    Wide,
}

/// The CSV of `records` (from [`super::store::Store::records`]) under `study`.
pub fn to_csv(study: &Study, records: &[Record], format: Format) -> Result<Vec<u8>, StudyError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let failed = |e: csv::Error| StudyError::Database(format!("cannot write the CSV: {e}"));
    let roles = study.roles();
    match format {
        Format::Long => {
            w.write_record(super::ratings::COLUMNS).map_err(failed)?;
            for r in records {
                let query = (r.query + 1).to_string();
                // Study order: sets, input before result, categories in order.
                let mut rows: Vec<(usize, usize, usize, &str, u8)> = Vec::new();
                for (image, category, rating) in &r.answers {
                    let c = study.categories.iter().position(|c| &c.name == category);
                    let (set, group) = match roles.get(image.as_str()) {
                        Some(Role::Input(k)) => (*k, 0),
                        Some(Role::Result(k)) => (*k, 1),
                        _ => continue,
                    };
                    if let Some(c) = c {
                        rows.push((set, group, c, category, *rating));
                    }
                }
                rows.sort_by_key(|&(s, g, c, ..)| (s, c, g));
                for (set, group, _, category, rating) in rows {
                    let group = if group == 0 { "input" } else { "result" };
                    w.write_record([
                        r.id.as_str(),
                        &query,
                        &study.sets[set].name,
                        category,
                        group,
                        &rating.to_string(),
                    ])
                    .map_err(failed)?;
                }
            }
        }
        Format::Wide => {
            // Columns: (image, category) in study order.
            let mut columns: Vec<(String, &str, &str)> = Vec::new();
            for s in &study.sets {
                for (group, image) in [("input", &s.input), ("result", &s.result)] {
                    for c in &study.categories {
                        columns.push((format!("{}/{group}/{}", s.name, c.name), image, &c.name));
                    }
                }
            }
            for f in &study.fillers {
                for c in &study.categories {
                    columns.push((format!("filler/{f}/{}", c.name), f, &c.name));
                }
            }
            let mut header = vec!["participant", "query", "completed"];
            header.extend(columns.iter().map(|c| c.0.as_str()));
            w.write_record(&header).map_err(failed)?;
            for r in records {
                let mut row = vec![
                    r.id.clone(),
                    (r.query + 1).to_string(),
                    u8::from(r.completed).to_string(),
                ];
                for (_, image, category) in &columns {
                    let v = r
                        .answers
                        .iter()
                        .find(|(i, c, _)| i == image && c == category)
                        .map_or(String::new(), |a| a.2.to_string());
                    row.push(v);
                }
                w.write_record(&row).map_err(failed)?;
            }
        }
    }
    w.into_inner()
        .map_err(|e| StudyError::Database(format!("cannot write the CSV: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::design::{self, ImageSet, FORMAT};

    #[test]
    fn long_rows_follow_the_study_and_read_back() {
        let study = Study {
            format: FORMAT.into(),
            title: String::new(),
            seed: 1,
            consent: vec![],
            question: String::new(),
            sets: vec![ImageSet {
                name: "set, one".into(),
                input: "a.png".into(),
                result: "b.png".into(),
            }],
            fillers: vec!["f.png".into()],
            categories: design::paper_categories(),
            likert: design::PAPER_LIKERT.iter().map(|s| s.to_string()).collect(),
            queries: vec![vec!["f.png".into(), "a.png".into(), "b.png".into()]],
            sources: Default::default(),
        };
        let rec = Record {
            id: "abc".into(),
            query: 0,
            completed: true,
            answers: vec![
                ("b.png".into(), "Calm".into(), 4),
                ("f.png".into(), "Calm".into(), 1),
                ("a.png".into(), "Calm".into(), 2),
                ("a.png".into(), "Sad".into(), 5),
            ],
        };
        let long =
            String::from_utf8(to_csv(&study, std::slice::from_ref(&rec), Format::Long).unwrap())
                .unwrap();
        let lines: Vec<&str> = long.lines().collect();
        assert_eq!(
            lines[0],
            "participant,query,image_set,category,group,rating"
        );
        assert_eq!(lines[1], "abc,1,\"set, one\",Sad,input,5");
        assert_eq!(lines[2], "abc,1,\"set, one\",Calm,input,2");
        assert_eq!(lines[3], "abc,1,\"set, one\",Calm,result,4");
        assert_eq!(lines.len(), 4, "the filler has no long row");
        let back = crate::study::ratings::read_long(&long).unwrap();
        assert_eq!(back.len(), 3);
        let wide = String::from_utf8(to_csv(&study, &[rec], Format::Wide).unwrap()).unwrap();
        let mut rows = csv::Reader::from_reader(wide.as_bytes());
        let header = rows.headers().unwrap().clone();
        let row = rows.records().next().unwrap().unwrap();
        let at = |name: &str| {
            row.get(header.iter().position(|h| h == name).unwrap())
                .unwrap()
                .to_string()
        };
        assert_eq!(header.len(), 3 + 3 * 6);
        assert_eq!(at("set, one/result/Calm"), "4");
        assert_eq!(at("filler/f.png/Calm"), "1");
        assert_eq!(at("set, one/result/Sad"), "");
        assert_eq!(at("completed"), "1");
    }
}
