# Benchmarks: Google Benchmark or plain harnesses. Figures and the commands that produced them
# go into bench/BENCHMARKS.md. Comparisons run side by side in one process (ratios), because
# these machines are shared and noisy.
function(metaroom_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE ${B_LIBS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE
    METAROOM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    METAROOM_REAL_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real")
  metaroom_target(${name})
endfunction()
# Engineer A: the meta-room operators vs PCL (issue 4).
metaroom_bench(difference_bench SOURCES difference_bench.cpp LIBS metaroom_core)
metaroom_bench(clustering_bench SOURCES clustering_bench.cpp LIBS metaroom_core)
# Issue 4 "Accuracy": the whole update on office-week against ground truth (run by hand).
metaroom_bench(metaroom_accuracy SOURCES metaroom_accuracy.cpp LIBS metaroom_core metaroom_config metaroom_sweep_dir nlohmann_json::nlohmann_json)
# Session 7 (conv): why earlier observations had no return where a shell hole was added.
metaroom_bench(dropout_trace SOURCES dropout_trace.cpp LIBS metaroom_sim)
# storage (issue 5): codec vs PCL binary_compressed PCD, and the 2,000-observation scale run.
metaroom_bench(storage_bench SOURCES storage_bench.cpp LIBS metaroom_storage)
metaroom_bench(sim_bench SOURCES sim_bench.cpp LIBS metaroom_sim)
# Engineer B (issue 4, stage 3): NDT vs GICP vs point-to-plane ICP on simulator sweeps and real scans.
metaroom_bench(registration_bench SOURCES registration_bench.cpp LIBS metaroom_core metaroom_sim)
# Session 6 (real): where room_scan2 really sits, by agreement of full-resolution registrations.
metaroom_bench(real_registration_study SOURCES real_registration_study.cpp LIBS metaroom_core)
metaroom_bench(corridor_experiment SOURCES corridor_experiment.cpp LIBS metaroom_core metaroom_sim)
# Engineer "speed" (issue 4): whole update vs a reference-style PCL pipeline, memory, scaling.
metaroom_bench(pipeline_bench SOURCES pipeline_bench.cpp LIBS metaroom_core metaroom_config metaroom_sim)
# Objects (issue 7): re-identification, classes, pick-up, change reports, anomalies on sim data.
metaroom_bench(objects_accuracy SOURCES objects_accuracy.cpp LIBS metaroom_core metaroom_sweep_dir nlohmann_json::nlohmann_json)
# metaroomd (issue 6): stored-ack latency, 3-robot throughput, peak memory (real process).
metaroom_bench(ingest_bench SOURCES ingest_bench.cpp LIBS metaroom_dds metaroom_storage)
# Query API (issue 8): trajectory / object query latency over DDS loopback on a 100,000-object store.
metaroom_bench(query_bench SOURCES query_bench.cpp
  LIBS metaroom_query_service metaroom_ctl_lib metaroom_daemon_lib)
