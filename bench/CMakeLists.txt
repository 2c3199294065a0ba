# Benchmarks: figures and same-run baselines, never assertions. See docs/performance.md.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE anglegw_gateway anglegw_sim anglegw_eol benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE
    ANGLEGW_BENCH_SOURCE_DIR="${ANGLEGW_SOURCE_DIR}" ANGLEGW_BENCH_SHARED_DIR="${ANGLEGW_SHARED_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endforeach()
# Accuracy programs (plain main, print tables).
file(GLOB accuracy_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_accuracy.cpp)
foreach(source ${accuracy_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE anglegw_gateway anglegw_sim anglegw_eol)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endforeach()
# Live comparison helpers (bench/live_bench.sh): a plain forwarder on the gateway's transport and a
# latency/loss probe with kernel receive timestamps.
add_executable(forwarder ${CMAKE_CURRENT_SOURCE_DIR}/forwarder.cpp)
target_link_libraries(forwarder PRIVATE anglegw_gateway)
add_executable(latency_probe ${CMAKE_CURRENT_SOURCE_DIR}/latency_probe.cpp)
set_target_properties(forwarder latency_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
