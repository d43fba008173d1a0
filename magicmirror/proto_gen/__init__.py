"""Generated protobuf modules (do not edit; `make proto` regenerates them from proto/).

live_pb2: the live-session messages of proto/magicmirror/v1/live.proto.
"""
