// Helpers shared by eval's .cpp files (not part of its API).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace palsim::eval::internal {

/// Shortest decimal that reads back to the same double ("nan" for NaN).
std::string shortest(double v);
/// v with `decimals` digits after the point ("%.*f"; "nan" for NaN).
std::string fixed(double v, int decimals);

/// Writes `content` to path + ".tmp", then renames it to path. Throws EvalError naming the path.
void writeFileAtomic(const std::string& path, const std::string& content);

/// Nearest-rank percentile (p in [0, 1]) of values (sorted in place); NaN when empty.
double percentile(std::vector<double>* values, double p);

/// A comma-separated text file read whole. Blank lines are skipped; lines starting with '#' are
/// comments, except the header: the last '#' line with a comma before the first data row (or, when
/// none has a comma, the last '#' line before it); its names are split at the commas and trimmed,
/// the '#' dropped. A UTF-8 BOM, CRLF line ends and spaces or tabs around the
/// fields are accepted; a trailing comma does not make an extra column.
struct CsvFile {
  struct Row {
    long line = 0;  ///< 1-based line number in the file
    std::vector<std::string> fields;
  };
  std::string path;
  std::vector<std::string> header;  ///< empty when no '#' line comes before the data
  long header_line = 0;
  std::vector<Row> rows;

  /// Index of the header column `name`; std::nullopt when there is none.
  std::optional<std::size_t> column(const std::string& name) const;
};

/// Reads path. EvalError "PATH: cannot open the file (reason)" when it cannot be read.
CsvFile readCsvFile(const std::string& path);

/// EvalError "PATH: line N: what" (just "PATH: what" for line 0).
[[noreturn]] void csvFail(const std::string& path, long line, const std::string& what);

/// Field `col` of a row as an integer / a finite double (or NaN when allow_nan: "nan"), with a
/// located error "PATH: line N: column 'name': expected ..., got '...'" otherwise. col < fields.size().
std::int64_t csvInt(const CsvFile& file, const CsvFile::Row& row, std::size_t col, const std::string& name);
double csvNumber(const CsvFile& file, const CsvFile::Row& row, std::size_t col, const std::string& name,
                 bool allow_nan);

}  // namespace palsim::eval::internal
