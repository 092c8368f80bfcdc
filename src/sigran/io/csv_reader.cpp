// Numeric CSV files read back (see csv_reader.hpp).
#include "sigran/io/csv_reader.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace sigran {

std::vector<std::vector<double>> read_numeric_csv(const std::filesystem::path& path,
                                                  std::string_view header_start, std::size_t columns) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line) || line.rfind(header_start, 0) != 0)
    throw std::runtime_error(path.string() + ": not the expected file (its header should start with '" +
                             std::string(header_start) + "')");
  std::vector<std::vector<double>> rows;
  for (std::size_t number = 2; std::getline(in, line); ++number) {
    std::vector<double> row;
    std::istringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) {
      std::size_t used = 0;
      double x = 0.0;
      try {
        x = std::stod(field, &used);  // "nan" and "inf" as the writer prints them
      } catch (const std::out_of_range&) {
        x = 0.0, used = field.size();  // a subnormal number: zero within any use of these records
      } catch (const std::invalid_argument&) {
        used = 0;
      }
      if (used == 0 || used != field.size())
        throw std::runtime_error(path.string() + ":" + std::to_string(number) + ": not a number: '" + field +
                                 "'");
      row.push_back(x);
    }
    if (row.size() != columns)
      throw std::runtime_error(path.string() + ":" + std::to_string(number) + ": " +
                               std::to_string(row.size()) + " columns, expected " + std::to_string(columns));
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace sigran
