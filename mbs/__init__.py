"""The multibody solver: flexible bodies read from SID files, rigid bodies, joints, forces, statics and
dynamics of a system file. It never imports preprocess or reducer: the SID file is the contract."""
