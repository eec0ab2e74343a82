foreach(part eval planner viewer)
  add_subdirectory(${part})
endforeach()
