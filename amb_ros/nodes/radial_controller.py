from amb_ros.nodes.controller import main_radial as main

if __name__ == "__main__":
    raise SystemExit(main())
