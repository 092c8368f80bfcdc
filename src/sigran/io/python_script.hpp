// Runs a Python script of the repository (the figures) on a run directory: /usr/bin/python3 SCRIPT DIR,
// spawned without a shell, so that no path needs quoting.
#pragma once

#include <filesystem>

namespace sigran {

// True when the script exists and exited with status 0.
bool run_python_script(const std::filesystem::path& script, const std::filesystem::path& directory);

}  // namespace sigran
