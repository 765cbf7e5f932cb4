#pragma once
// Java .properties files (java.util.Properties.load), as Sweet Home 3D's furniture catalogues
// (PluginFurnitureCatalog.properties) store them: one "key = value" per logical line, the key
// ending at the first unescaped '=', ':' or white space; '#' and '!' start comment lines; a line
// ending in an odd number of backslashes continues on the next (its leading white space dropped);
// escapes \t \n \r \f \uXXXX (written out as UTF-8), and \c is c for any other c. Bytes are read as
// ISO 8859-1 (the format's encoding) and written out as UTF-8. A later key replaces an earlier one.
#include <map>
#include <string>
#include <string_view>

namespace surfsup::io {

// Throws Error "<where>:<line>: ..." for a malformed \u escape (fewer than 4 hex digits).
std::map<std::string, std::string> parse_properties(std::string_view text, const std::string& where);

}  // namespace surfsup::io
