rgbd_add_test(wire_messages_test SOURCES messages_test.cpp map_messages_test.cpp
                                     map_query_messages_test.cpp checked_type_test.cpp
  LIBS rgbd_wire
  LABELS wire QUICK)
