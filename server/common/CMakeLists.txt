democap_library(democap_common SOURCES status.cc flags.cc)
