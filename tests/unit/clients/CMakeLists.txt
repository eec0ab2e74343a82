foreach(part eval viewer)
  add_subdirectory(${part})
endforeach()
