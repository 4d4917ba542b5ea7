// Loads a URDF through the installed library and prints its degrees of freedom.
#include <iostream>

#include "proprio/core/multibody.h"
#include "proprio/core/urdf_loader.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: consumer ROBOT.urdf\n";
    return 2;
  }
  proprio::LoadOptions options;
  options.load_meshes = false;
  const proprio::Multibody model(proprio::loadUrdf(argv[1], options));
  std::cout << "dof " << model.robot().dof() << " nv " << model.nv() << "\n";
  return 0;
}
