//! Streaming reader and writer for Xsens MVN MVNX recordings, and REBA scoring of their frames.
