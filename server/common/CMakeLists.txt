democap_library(democap_common SOURCES clock.cc status.cc flags.cc input_text.cc)
# Apart from democap_common, which storage and geometry use without protobuf.
democap_library(democap_proto_json SOURCES proto_json.cc DEPS democap_common protobuf::libprotobuf)
