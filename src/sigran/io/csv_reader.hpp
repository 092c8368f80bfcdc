// Reads back the numeric CSV files the program writes (a header line of names, then rows of numbers):
// the lab tests' records, which a series or a replicates run reduces again after a resume.
#pragma once

#include <filesystem>
#include <string_view>
#include <vector>

namespace sigran {

// The rows of `path` (each of exactly `columns` numbers) after a header that starts with header_start;
// std::runtime_error naming the file and the line otherwise.
std::vector<std::vector<double>> read_numeric_csv(const std::filesystem::path& path,
                                                  std::string_view header_start, std::size_t columns);

}  // namespace sigran
