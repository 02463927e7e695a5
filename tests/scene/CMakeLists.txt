democap_test(scene_smoke_test SOURCES scene_smoke_test.cc DEPS democap_scene LABELS scene)
