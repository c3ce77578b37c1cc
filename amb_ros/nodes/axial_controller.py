from amb_ros.nodes.controller import main_axial as main

if __name__ == "__main__":
    raise SystemExit(main())
