democap_library(democap_common SOURCES clock.cc status.cc flags.cc)
