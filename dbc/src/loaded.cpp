#include "anglegw/dbc/loaded.hpp"

#include "anglegw/dbc/embedded.hpp"
#include "anglegw/dbc/parser.hpp"

namespace anglegw::dbc {

Result<std::unique_ptr<LoadedDbc>, Error> load_dbc(const std::string& path, bool strict,
                                                         std::vector<std::string>* warnings) {
  ParseOptions options;
  options.strict = strict;
  auto database = path.empty() ? parse_string(embedded_anglegw_dbc(), options, kEmbeddedDbcName)
                               : load_file(path, options);
  if (!database) return unexpected(to_error(database.error()));
  if (warnings) {
    for (const auto& warning : database->warnings) warnings->push_back(warning.to_string());
  }
  return adopt_dbc(std::move(database.value()), path.empty() ? std::string(kEmbeddedDbcName) : path);
}

std::unique_ptr<LoadedDbc> adopt_dbc(Database database, std::string name) {
  auto loaded = std::make_unique<LoadedDbc>();
  loaded->name = std::move(name);
  loaded->database = std::move(database);
  loaded->codec = Codec(loaded->database);  // after the move: the codec points into it
  return loaded;
}

}  // namespace anglegw::dbc
