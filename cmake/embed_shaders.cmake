# Writes OUT: a C++ table {name, source} of the resolved shader FILES found in DIR.
set(body "// Generated from shaders/ by cmake/embed_shaders.cmake. Do not edit.\n#include \"shaders/embedded.h\"\n\nnamespace arealight::shaders {\nnamespace {\nconst Source kSources[] = {\n")
foreach(f IN LISTS FILES)
  file(READ ${DIR}/${f} text)
  string(APPEND body "    {\"${f}\", R\"arealight_glsl(${text})arealight_glsl\"},\n")
endforeach()
string(APPEND body "};\n}  // namespace\n\nconst Source* find(std::string_view name) {\n  for (const Source& s : kSources) {\n    if (name == s.name) return &s;\n  }\n  return nullptr;\n}\n\n}  // namespace arealight::shaders\n")
file(WRITE ${OUT} "${body}")
