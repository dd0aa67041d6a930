# metaroom_sim: scene and RGB-D sensor simulator (arrives with the Simulator issue).
