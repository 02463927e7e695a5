foreach(test mate_condition and_or_graph order_state guidance screw_joint)
  democap_test(assembly_${test}_test
    SOURCES ${test}_test.cc
    DEPS democap_assembly nlohmann_json::nlohmann_json
    LABELS assembly)
endforeach()
