foreach(test lowpass_filter arc_length key_locations segmentation contact_points assembly_plan)
  democap_test(analysis_${test}_test
    SOURCES ${test}_test.cc
    DEPS democap_analysis
    LABELS analysis)
endforeach()
