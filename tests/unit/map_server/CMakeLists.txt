foreach(part core dds)
  add_subdirectory(${part})
endforeach()
