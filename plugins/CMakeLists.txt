# One folder per plugin; a new plugin is one folder and one line here.
add_subdirectory(uniform)
add_subdirectory(native)
add_subdirectory(sac)
add_subdirectory(td3)
if(BCPO_WITH_MUJOCO)
  add_subdirectory(mujoco)
endif()
