// Stand-in (tests only) for pluginlib/class_list_macros.hpp: PLUGINLIB_EXPORT_CLASS(Derived, Base)
// registers a factory; the stand-in exports it as the C symbol pluginlib_standin_create, which
// the replay looks up with dlsym (as class_loader finds the real registration).
#pragma once
#define PLUGINLIB_EXPORT_CLASS(class_type, base_class_type)                       \
  extern "C" base_class_type * pluginlib_standin_create() { return new class_type(); }
