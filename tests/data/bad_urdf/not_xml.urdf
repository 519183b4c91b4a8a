this is a robot, honestly
