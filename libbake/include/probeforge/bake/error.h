// libbake reports bad input by throwing Error; the CLI catches it at main() and prints
// "error: <message>". Messages start with the file and name the element:
// "scene.glb: mesh 3 primitive 0: index 812 out of range (vertex count 640)".
#pragma once

#include <stdexcept>
#include <string>

namespace probeforge::bake {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace probeforge::bake
