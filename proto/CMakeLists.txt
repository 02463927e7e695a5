# Generated protobuf and gRPC code, as its own library target.
set(DEMOCAP_PROTOS
  democap/v1/geometry.proto
  democap/v1/assembly_spec.proto
  democap/v1/hand.proto
  democap/v1/hand_mapping.proto
  democap/v1/scene.proto
  democap/v1/session.proto
  democap/v1/tracker.proto
  democap/v1/viewer.proto
  democap/v1/plan.proto
  democap/v1/archive.proto
  democap/v1/workcell.proto
  democap/v1/robot_program.proto
  democap/v1/audit.proto)
set(DEMOCAP_GRPC_PROTOS
  democap/v1/session.proto
  democap/v1/tracker.proto
  democap/v1/viewer.proto
  democap/v1/archive.proto
  democap/v1/robot_program.proto
  democap/v1/audit.proto)

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen_dir})
get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)
set(gen_srcs)
foreach(proto ${DEMOCAP_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" base ${proto})
  set(outs ${gen_dir}/${base}.pb.cc ${gen_dir}/${base}.pb.h)
  set(args --cpp_out=${gen_dir})
  if(proto IN_LIST DEMOCAP_GRPC_PROTOS)
    list(APPEND outs ${gen_dir}/${base}.grpc.pb.cc ${gen_dir}/${base}.grpc.pb.h)
    list(APPEND args --grpc_out=${gen_dir} --plugin=protoc-gen-grpc=${grpc_cpp_plugin})
  endif()
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc ${args} -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto} protobuf::protoc
    COMMENT "protoc ${proto}")
  list(APPEND gen_srcs ${outs})
endforeach()

add_library(democap_proto STATIC ${gen_srcs})
target_include_directories(democap_proto PUBLIC ${gen_dir})
target_link_libraries(democap_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
