# The C++ core in layers, each a folder and a static library; a layer links only the layers
# below it, so an include of a higher layer's header does not compile (docs/ARCHITECTURE.md):
#   model < estimation, control, sim < io < app; config (default.yaml as the structs'
#   initialisers, generated) below estimation, control and sim
add_subdirectory(config)
add_subdirectory(model)
add_subdirectory(estimation)
add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(io)
add_subdirectory(app)

# Eigen (and, above sim, nlohmann/json) is in nearly every source of every layer: each layer
# parses it once per build, not once per source (a second of compiler time per source in
# Release, two under the sanitizers).
foreach(layer model estimation control sim io app)
  target_precompile_headers(obsloc_${layer} PRIVATE <Eigen/Dense>)
endforeach()
foreach(layer io app)
  target_precompile_headers(obsloc_${layer} PRIVATE <nlohmann/json.hpp>)
endforeach()
