// Output files of the CLI: all-or-nothing writes, so a failed run leaves nothing that looks complete.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace palsim::cli {

/// Every (path, bytes) is written to path + ".tmp" first; only when all were written are they
/// renamed into place (the folders must exist). InputError naming the path otherwise,
/// with the temporaries removed.
void writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files);

}  // namespace palsim::cli
