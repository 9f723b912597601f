//! The sweep's table as CSV (RFC 4180, a header line, empty cells for null) and as Parquet
//! (one typed, nullable column per field, zstd-compressed), written in row groups so that the
//! memory they take does not grow with the sweep.

use super::rows::{Column, Kind, Row};
use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical, ZstdLevel};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use serde_json::Value;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::Arc;

/// Rows per Parquet row group (and per batch held in memory).
pub const ROW_GROUP: usize = 4096;

/// Writes the table to `csv` and `parquet` (temporary files renamed into place, so a reader
/// never sees half a table); `batches` yields the rows in order, a batch at a time.
pub fn write(
    columns: &[Column],
    batches: &mut dyn Iterator<Item = std::io::Result<Vec<Row>>>,
    csv: &Path,
    parquet: &Path,
) -> Result<(), String> {
    let csv_tmp = csv.with_extension("csv.partial");
    let pq_tmp = parquet.with_extension("parquet.partial");
    let err = |p: &Path, e: &dyn std::fmt::Display| format!("cannot write {}: {e}", p.display());
    let mut csv_out = BufWriter::new(File::create(&csv_tmp).map_err(|e| err(&csv_tmp, &e))?);
    let header: Vec<String> = columns.iter().map(|c| csv_field(&c.name)).collect();
    writeln!(csv_out, "{}", header.join(",")).map_err(|e| err(&csv_tmp, &e))?;
    let file = File::create(&pq_tmp).map_err(|e| err(&pq_tmp, &e))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).map_err(|e| err(&pq_tmp, &e))?))
        .set_created_by(format!("safeflight {}", env!("CARGO_PKG_VERSION")))
        .build();
    let mut pq = SerializedFileWriter::new(file, Arc::new(parquet_schema(columns)), Arc::new(props))
        .map_err(|e| err(&pq_tmp, &e))?;
    for batch in batches {
        let batch = batch.map_err(|e| format!("cannot read the sweep's rows: {e}"))?;
        if batch.is_empty() {
            continue;
        }
        for row in &batch {
            let cells: Vec<String> = columns.iter().map(|c| csv_cell(row.get(&c.name))).collect();
            writeln!(csv_out, "{}", cells.join(",")).map_err(|e| err(&csv_tmp, &e))?;
        }
        write_group(&mut pq, columns, &batch).map_err(|e| err(&pq_tmp, &e))?;
    }
    pq.close().map_err(|e| err(&pq_tmp, &e))?;
    csv_out.into_inner().map_err(|e| err(&csv_tmp, &e.error()))?.sync_all().map_err(|e| err(&csv_tmp, &e))?;
    std::fs::rename(&csv_tmp, csv).map_err(|e| err(csv, &e))?;
    std::fs::rename(&pq_tmp, parquet).map_err(|e| err(parquet, &e))?;
    Ok(())
}

/// Only the columns that do not hold wall-clock times (the table is then the same bytes
/// whatever the machine, the load and the number of jobs).
pub fn without_wall_clock(columns: &[Column]) -> Vec<Column> {
    columns.iter().filter(|c| !c.wall_clock).cloned().collect()
}

fn parquet_schema(columns: &[Column]) -> Type {
    let fields = columns
        .iter()
        .map(|c| {
            let (physical, logical) = match c.kind {
                Kind::Int => (
                    Physical::INT64,
                    Some(LogicalType::Integer(parquet::basic::IntType { bit_width: 64, is_signed: false })),
                ),
                Kind::Float => (Physical::DOUBLE, None),
                Kind::Bool => (Physical::BOOLEAN, None),
                Kind::Text => (Physical::BYTE_ARRAY, Some(LogicalType::String)),
            };
            Arc::new(
                Type::primitive_type_builder(&c.name, physical)
                    .with_repetition(Repetition::OPTIONAL)
                    .with_logical_type(logical)
                    .build()
                    .expect("a valid column type"),
            )
        })
        .collect();
    Type::group_type_builder("safeflight_sweep").with_fields(fields).build().expect("a valid schema")
}

fn write_group(
    pq: &mut SerializedFileWriter<File>,
    columns: &[Column],
    rows: &[Row],
) -> parquet::errors::Result<()> {
    let mut group = pq.next_row_group()?;
    for c in columns {
        let cells: Vec<Option<&Value>> =
            rows.iter().map(|r| r.get(&c.name).filter(|v| !v.is_null())).collect();
        let levels: Vec<i16> = cells.iter().map(|v| i16::from(v.is_some())).collect();
        let present = cells.iter().flatten();
        let mut writer = group.next_column()?.expect("one writer per column");
        match c.kind {
            Kind::Int => {
                // Unsigned 64-bit, stored in INT64's bits (the UINT_64 logical type).
                let v: Vec<i64> = present.map(|v| v.as_u64().unwrap_or_default() as i64).collect();
                writer.typed::<Int64Type>().write_batch(&v, Some(&levels), None)?;
            }
            Kind::Float => {
                let v: Vec<f64> = present.map(|v| v.as_f64().unwrap_or(f64::NAN)).collect();
                writer.typed::<DoubleType>().write_batch(&v, Some(&levels), None)?;
            }
            Kind::Bool => {
                let v: Vec<bool> = present.map(|v| v.as_bool().unwrap_or_default()).collect();
                writer.typed::<BoolType>().write_batch(&v, Some(&levels), None)?;
            }
            Kind::Text => {
                let v: Vec<ByteArray> = present.map(|v| ByteArray::from(text(v).as_str())).collect();
                writer.typed::<ByteArrayType>().write_batch(&v, Some(&levels), None)?;
            }
        }
        writer.close()?;
    }
    group.close()?;
    Ok(())
}

fn text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn csv_cell(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::Bool(b)) => b.to_string(),
        // Shortest text that reads back to the same double (exponent for very small and large).
        Some(Value::Number(n)) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (_, Some(i), _) => i.to_string(),
            (_, _, Some(f)) => format!("{f:?}"),
            _ => n.to_string(),
        },
        Some(Value::String(s)) => csv_field(s),
        Some(other) => csv_field(&other.to_string()),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_owned() }
}

#[cfg(test)]
mod test {
    use super::*;
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use serde_json::json;

    #[test]
    fn csv_quotes_and_parquet_reads_back_with_nulls() {
        let columns = vec![
            Column { name: "run".into(), kind: Kind::Int, wall_clock: false },
            Column { name: "x".into(), kind: Kind::Float, wall_clock: false },
            Column { name: "ok".into(), kind: Kind::Bool, wall_clock: false },
            Column { name: "why".into(), kind: Kind::Text, wall_clock: true },
        ];
        let mut a = Row::new();
        a.insert("run".into(), json!(u64::MAX));
        a.insert("x".into(), json!(1e-7));
        a.insert("ok".into(), json!(true));
        a.insert("why".into(), json!("a, \"quoted\" reason"));
        let mut b = Row::new();
        b.insert("run".into(), json!(1));
        let dir = std::env::temp_dir().join(format!("safeflight-tables-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (csv, pq) = (dir.join("t.csv"), dir.join("t.parquet"));
        let mut batches = vec![Ok(vec![a, b])].into_iter();
        write(&columns, &mut batches, &csv, &pq).unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        assert_eq!(text, "run,x,ok,why\n18446744073709551615,1e-7,true,\"a, \"\"quoted\"\" reason\"\n1,,,\n");
        let reader = SerializedFileReader::new(File::open(&pq).unwrap()).unwrap();
        assert_eq!(reader.metadata().file_metadata().num_rows(), 2);
        let rows: Vec<String> = reader.get_row_iter(None).unwrap().map(|r| r.unwrap().to_string()).collect();
        assert_eq!(
            rows[0],
            "{run: 18446744073709551615, x: 0.0000001, ok: true, why: \"a, \"quoted\" reason\"}"
        );
        assert_eq!(rows[1], "{run: 1, x: null, ok: null, why: null}");
        assert_eq!(without_wall_clock(&columns).len(), 3);
        let _ = std::fs::remove_dir_all(dir);
    }
}
