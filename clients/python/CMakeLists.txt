# The Python client (docs/python.md). Its package is copied to
# build/clients/python/democap/ and the stubs of proto/ generated into
# build/clients/python/democap/v1/ (protoc --python_out, grpc_python_plugin),
# so that PYTHONPATH=build/clients/python is all it takes to import democap.
find_program(DEMOCAP_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
set(py_root ${CMAKE_CURRENT_BINARY_DIR})
file(GLOB py_protos CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/proto/democap/v1/*.proto)
set(py_outs)
foreach(proto ${py_protos})
  get_filename_component(base ${proto} NAME_WE)
  list(APPEND py_outs ${py_root}/democap/v1/${base}_pb2.py ${py_root}/democap/v1/${base}_pb2_grpc.py)
endforeach()
add_custom_command(
  OUTPUT ${py_outs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${py_root}/democap/v1
  COMMAND protobuf::protoc -I ${PROJECT_SOURCE_DIR}/proto --python_out=${py_root}
    --grpc_python_out=${py_root} --plugin=protoc-gen-grpc_python=${DEMOCAP_GRPC_PYTHON_PLUGIN}
    ${py_protos}
  DEPENDS ${py_protos} protobuf::protoc
  COMMENT "protoc --python_out, grpc_python_plugin: democap/v1 stubs")
foreach(src __init__.py client.py arrays.py)
  configure_file(democap/${src} ${py_root}/democap/${src} COPYONLY)
endforeach()
file(WRITE ${py_root}/democap/v1/__init__.py "")
add_custom_target(democap_python ALL DEPENDS ${py_outs})
