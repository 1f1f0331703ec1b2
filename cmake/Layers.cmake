# The layers of lib/, bottom up, and the layers each one may use. Read by CMakeLists.txt (one
# static library per layer, linked to the ones below it) and by CheckLayers.cmake (which fails the
# build when a source includes a header of a layer it may not use).
set(MVPOSE_LAYERS core geometry data synth models eval train deploy bench)
set(MVPOSE_LAYER_USES_core "")
set(MVPOSE_LAYER_USES_geometry core)
set(MVPOSE_LAYER_USES_data core geometry)
set(MVPOSE_LAYER_USES_synth core geometry data)
set(MVPOSE_LAYER_USES_models core geometry)
set(MVPOSE_LAYER_USES_eval core geometry data models)
set(MVPOSE_LAYER_USES_train core geometry data models eval)
set(MVPOSE_LAYER_USES_deploy core geometry data models eval train)
# Benchmarks measure the layers they name and nothing depends on them.
set(MVPOSE_LAYER_USES_bench core geometry data models eval)
