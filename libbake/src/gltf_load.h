// Reading a glTF file with tinygltf, shared by the import and the export (which reloads the
// source to write a fixed copy of it).
#pragma once

#include <tiny_gltf.h>

#include <cstdio>
#include <cstring>
#include <string>

namespace probeforge::bake::detail {

// Binary or text by content, not name: a .gltf that is really binary still loads. On failure
// `err` holds tinygltf's message without trailing whitespace.
inline bool load_gltf_model(const std::string& file, tinygltf::Model& model, std::string& err, std::string& warn) {
  char magic[4] = {};
  if (FILE* f = std::fopen(file.c_str(), "rb")) {
    if (std::fread(magic, 1, 4, f) != 4) std::memset(magic, 0, 4);
    std::fclose(f);
  }
  tinygltf::TinyGLTF loader;
  const bool ok = std::memcmp(magic, "glTF", 4) == 0 ? loader.LoadBinaryFromFile(&model, &err, &warn, file)
                                                     : loader.LoadASCIIFromFile(&model, &err, &warn, file);
  while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
  return ok;
}

}  // namespace probeforge::bake::detail
