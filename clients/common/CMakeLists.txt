# What every client shares: the gRPC channel and status names.
democap_library(democap_client_common
  SOURCES grpc_client.cc
  DEPS gRPC::grpc++)
